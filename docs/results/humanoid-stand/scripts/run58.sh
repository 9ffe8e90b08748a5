#!/usr/bin/env bash
# Run 58: the small-budget-simba-narrow preset on seed 4 again, alone on the machine at 2 threads: run 57's command
# (runs 50, 52, 53, 55 and 56's with --seed 4) under a new run name. Run 57 reached 100k in the thirty-first session
# and was lost with its VM (its checkpoint and replay buffer lived only there), so seed 4 starts over from step 0 at
# the start of the thirty-second session. The question: does seed 4 reach 600 within 2 hours of training (only seed 0
# does) and within 1M control steps (seeds 0 and 2 do, 1 and 3 do not)? A 1M run takes ~3 h here, more than a
# session: the run is stopped by hand after an evaluation and checkpoint before the session ends; --resume continues
# it from the checkpoint (model + replay buffer, on this VM only) if the VM survives.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 4 --out runs/zoo58 \
    --run-name humanoid-stand-s4-run58-simba-narrow-2threads "$@" >> runs/stand-run58.log 2>&1 &
