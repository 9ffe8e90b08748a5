#!/usr/bin/env bash
# Run 51: the small-budget-simba-narrow preset with a batch of 128 (half the update's matrix-product work: 16.4 ms
# against the preset's 26.0 ms and SAC's 18.9 ms in one update_speed.py call on this session's VM), seed 0, alone on
# the machine at 2 threads (run 49's conditions: 672.1 at 550k control steps in 1.55 h with batch 256). The
# question: does the cheaper update learn as well per control step, and so reach 1M control steps within a session?
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow --set batch_size=128 \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo51 \
    --run-name humanoid-stand-s0-run51-simba-narrow-b128-2threads "$@" >> runs/stand-run51.log 2>&1 &
