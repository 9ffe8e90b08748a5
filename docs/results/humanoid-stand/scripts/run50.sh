#!/usr/bin/env bash
# Run 50: the small-budget-simba-narrow preset on seed 2, alone on the machine at 2 threads (run 49's conditions,
# which gave seed 0's 2-hour figure). Runs 47-48 (seeds 1-2, 1 thread each, side by side) reached 482.0 and 572.4
# at 650k control steps; their checkpoints were lost with the VM between sessions, so they could not be continued
# to 1M. The question: seed 2's return at the 2-hour mark on the 2-hour budget's own conditions.
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo50 \
    --run-name humanoid-stand-s2-run50-simba-narrow-2threads "$@" >> runs/stand-run50.log 2>&1 &
