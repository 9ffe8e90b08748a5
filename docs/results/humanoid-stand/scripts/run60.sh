#!/usr/bin/env bash
# Run 60: the small-budget-simba-narrow-e2 preset (run 59's configuration) on seed 1, alone on the machine at 2
# threads. Run 59 met >= 600 within 2 hours on seed 0 (703.9 at 700k control steps in 1.55 h); the narrow preset's
# seed 1 (run 52) was its worst seed (~340 at the 2-hour mark, 512.5 at 1M). The question: does the cheaper critic,
# at ~0.8x the narrow preset's update time, carry seed 1 to >= 600 within 1M control steps, or within 2 hours?
# Seed 1 is the next seed in order, not chosen for its odds.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 1 --out runs/zoo60 \
    --run-name humanoid-stand-s1-run60-narrow-e2-2threads "$@" >> runs/stand-run60.log 2>&1 &
