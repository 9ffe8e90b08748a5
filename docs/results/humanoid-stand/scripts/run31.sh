#!/usr/bin/env bash
# Run 31: the small-budget-sac preset (= run 26), seed 2: the third seed of the preset.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 2 --out runs/zoo31 \
    --run-name humanoid-stand-s2-run31-small-budget-sac > runs/stand-run31.log 2>&1 &
