#!/usr/bin/env bash
# Walk run 1: MOMPO's walk teacher from scratch with the small-budget-sac preset on the upright-start, head-drop-
# terminating walk (mompo/humanoid-walk-upright-terminating-v0), 1.2M control steps (the shipped SAC teacher's budget).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-walk-upright-terminating --preset small-budget-sac \
    --steps 1200000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo-walk-mompo \
    --run-name humanoid-walk-upright-terminating-s0-walk01-small-budget-sac > runs/walk01.log 2>&1 &
