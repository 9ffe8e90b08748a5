#!/usr/bin/env bash
# Run 37: the small-budget-sac preset with twice its replay ratio: one update per agent step (train_freq=1;
# the preset: one per 2 agent steps), i.e. 0.5 update per control step (action repeat 2), the ratio of the
# published small-budget results (../shared/HUMANOID_CPU.md: SimbaV2 UTD1, MR.Q). Seed 0, 1 thread, fp32 (this
# session's machine, an AVX2-only AMD EPYC, has no native bf16: the preset's bf16 update ran 9.8x slower than fp32).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set train_freq=1 \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo37 \
    --run-name humanoid-stand-s0-run37-small-budget-sac-train-freq1 > runs/stand-run37.log 2>&1 &
