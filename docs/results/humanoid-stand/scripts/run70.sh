#!/usr/bin/env bash
# Run 70: run 64's command (the small-budget-simba-narrow-e2 preset with reward_scale="auto", seed 0, alone at 2
# threads) on the Zen 5 VM of runs 66-69, where the e2 preset alone (run 66) ended at 548.0 at 1M control steps. On
# the AVX2 VM run 64 was ahead of run 59 (the preset alone) at every evaluation from 250k to 650k and reached 614.7
# at 700k; the question: do the seed-0 targets (>= 600 within 1M control steps and 2 hours) and the e2
# update's <= 12 ms hold together on this VM with the scaling.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo70 \
    --run-name humanoid-stand-s0-run70-narrow-e2-rscale-2threads "$@" >> runs/stand-run70.log 2>&1 &
