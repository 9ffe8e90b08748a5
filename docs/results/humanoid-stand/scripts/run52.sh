#!/usr/bin/env bash
# Run 52: the small-budget-simba-narrow preset on seed 1, alone on the machine at 2 threads (runs 49 and 50's
# conditions, which gave seeds 0 and 2 their 2-hour figures). Run 47 (seed 1, 1 thread beside run 48) reached 482.0
# at 650k control steps; its checkpoints went with the VM. The question: seed 1's return at the 2-hour mark on the
# 2-hour budget's own conditions, and (continued with --resume in a later session, if the checkpoint survives) at 1M.
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 1 --out runs/zoo52 \
    --run-name humanoid-stand-s1-run52-simba-narrow-2threads "$@" >> runs/stand-run52.log 2>&1 &
