#!/usr/bin/env bash
# Run 34: the small-budget-sac preset with SAC's entropy coefficient starting at 0.01 (SimBa's and SimbaV2's initial
# temperature) in place of 1.0, seed 0: one lever against run 26.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set 'entropy_coef="auto_0.01"' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 0 --out runs/zoo34 \
    --run-name humanoid-stand-s0-run34-small-budget-sac-alpha0.01 > runs/stand-run34.log 2>&1 &
