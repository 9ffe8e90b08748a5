#!/usr/bin/env bash
# Run 66: run 59's configuration (the small-budget-simba-narrow-e2 preset, seed 0, alone at 2 threads) on the fortieth
# session's VM, an AVX-512 Zen 5 type where the preset's update timed 9.9 ms (docs/benchmarks.md): the seed-0
# target (>= 600 within 1M control steps and within 2 hours) and its <= 12 ms update measured on one machine.
# Run 65 (e2 + reward_scale="auto", seed 1) was stopped at 150k control steps to give it the machine.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo66 \
    --run-name humanoid-stand-s0-run66-narrow-e2-2threads "$@" >> runs/stand-run66.log 2>&1 &
