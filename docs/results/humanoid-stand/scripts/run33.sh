#!/usr/bin/env bash
# Run 33: the small-budget-sac preset with running observation normalisation inside the policy (actor and critics), seed 1.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 1 --out runs/zoo33 \
    --run-name humanoid-stand-s1-run33-small-budget-sac-obsnorm > runs/stand-run33.log 2>&1 &
