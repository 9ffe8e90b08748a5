#!/usr/bin/env bash
# Run 30: the small-budget-sac preset (= run 26) with 3-step returns in the critic's target (n_steps=3, as
# DrQ-v2 and D4PG use on the DMC humanoid), seed 0. One lever against run 26.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set n_steps=3 \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo30 \
    --run-name humanoid-stand-s0-run30-small-budget-sac-nstep3 > runs/stand-run30.log 2>&1 &
