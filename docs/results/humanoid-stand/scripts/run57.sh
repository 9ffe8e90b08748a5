#!/usr/bin/env bash
# Run 57: the small-budget-simba-narrow preset on a fifth seed (seed 4), alone on the machine at 2 threads (runs 50,
# 52, 53, 55 and 56's command with --seed 4), started at the end of the thirty-first session. The question: how many
# of the preset's seeds reach 600 within 1M control steps (seeds 0 and 2 do, 1 and 3 do not) and within 2 hours
# (seed 0 only). A 1M run takes ~3 h here, more than a session: the run is stopped by hand after an evaluation and
# checkpoint before the session ends and continued from its checkpoint (model + replay buffer, on this VM only) in
# the next one with --resume, if the VM survives.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 4 --out runs/zoo57 \
    --run-name humanoid-stand-s4-run57-simba-narrow-2threads "$@" >> runs/stand-run57.log 2>&1 &
