#!/usr/bin/env bash
# Run 37 continued: from its last slim checkpoint (600k env steps, 300k agent steps; no replay buffer, so the
# trainer refills 5,000 agent steps before it updates again) to 1M env steps. Same command with --resume.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set train_freq=1 \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo37 \
    --run-name humanoid-stand-s0-run37-small-budget-sac-train-freq1 --resume > runs/stand-run37-resume.log 2>&1 &
