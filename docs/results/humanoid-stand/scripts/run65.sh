#!/usr/bin/env bash
# Run 65: runs 63-64's command (the small-budget-simba-narrow-e2 preset with the corrected reward_scale="auto", alone
# on the machine at 2 threads) on seed 1, where the preset alone (run 60) reached >= 600 within 2 hours. With run 64
# (seed 0) and runs 62-63 (seed 2), the third seed of the question whether the scaling should join the preset.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 1 --out runs/zoo65 \
    --run-name humanoid-stand-s1-run65-narrow-e2-rscale-2threads "$@" >> runs/stand-run65.log 2>&1 &
