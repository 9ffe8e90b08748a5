#!/usr/bin/env bash
# Run 61: the small-budget-simba-narrow-e2 preset on seed 2, alone on the machine at 2 threads. Runs 59 and 60 met
# >= 600 within 1M control steps and within 2 hours on seeds 0 and 1 (703.9 at 700k in 1.55 h; 665.8 at 750k in
# 1.96 h). The question: does seed 2 meet them too? The narrow preset's seed 2 (run 56) reached 612.0 at 1M but not
# within 2 hours. Seed 2 is the next seed in order, not chosen for its odds.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo61 \
    --run-name humanoid-stand-s2-run61-narrow-e2-2threads "$@" >> runs/stand-run61.log 2>&1 &
