#!/usr/bin/env bash
# SB3's SAC (its defaults: MLP 256x256, lr 3e-4, batch 256, tau 0.005, automatic entropy) at MOMPO's small-budget
# update budget (action repeat 2, one update per 2 agent steps, learning_starts 5000), seed 0, to 1M control steps,
# 2 threads alone: the reference curve of issue 8 (the seventh measurement stopped at 600k).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_sb3.experiments run humanoid-stand-from-scratch --setting "SAC (same update budget)" \
    --seeds 1 --no-ray --threads 2 --steps 1000000 --out outputs/sac-stand-1m > outputs/sac-stand-1m.log 2>&1 &
