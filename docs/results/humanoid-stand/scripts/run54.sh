#!/usr/bin/env bash
# Run 54: run 53 again (the small-budget-simba-narrow preset on seed 2, at 2 threads; unit tests ran beside it), started
# in the twenty-seventh session (an AVX2-only VM) to be carried to 1M control steps across sessions from its
# checkpoints (run 50's and run 53's went with their VMs at 750k). The question: seed 2's return at 1M.
# It went with that VM (an environment restart) before any of its evaluations was committed: no results (summary.md).
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo54 \
    --run-name humanoid-stand-s2-run54-simba-narrow-2threads "$@" >> runs/stand-run54.log 2>&1 &
