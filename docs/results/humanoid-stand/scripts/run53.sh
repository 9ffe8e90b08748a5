#!/usr/bin/env bash
# Run 53: run 50 again (the small-budget-simba-narrow preset on seed 2, alone on the machine at 2 threads), started
# in the twenty-fourth session to be carried to 1M control steps across sessions from its checkpoints (run 50's went
# with its VM at 750k). Run 49 repeated run 46's evaluations to the digit at 2 threads; whether run 53 repeats run
# 50's on this VM is the first thing it shows. The question: seed 2's return at 1M.
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo53 \
    --run-name humanoid-stand-s2-run53-simba-narrow-2threads "$@" >> runs/stand-run53.log 2>&1 &
