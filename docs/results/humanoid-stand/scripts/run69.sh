#!/usr/bin/env bash
# Run 69: run 49's command (the small-budget-simba-narrow preset, fp32, seed 0, alone at 2 threads) on the AVX-512
# Zen 5 VM: the fp32 control for run 68 (the same preset with bf16 critics, at the reward floor to 400k control steps
# on this VM). Run 49 (an earlier AVX-512 VM) left the floor at 200k (43.1) and reached 672.1 at 550k.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo69 \
    --run-name humanoid-stand-s0-run69-narrow-2threads "$@" >> runs/stand-run69.log 2>&1 &
