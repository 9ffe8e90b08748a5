#!/usr/bin/env bash
# Run 49: run 46 again (the small-budget-simba-narrow preset, seed 0, 2 threads), alone on the machine, with the
# ReLU whose compiled backward reads the output's sign (commit 9dc1b9b: the same values and gradients, the update
# 20.8 -> 17.8 ms). The question: the 2-hour target on seed 0 (run 46: 563.8 at the 2-hour mark, with other work
# beside it on parts of its run; 672.1 at 2.24 h).
# Runs 47-48 (seeds 1-2) were paused (SIGSTOP) while this ran alone, then continued.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo49 \
    --run-name humanoid-stand-s0-run49-simba-narrow-sign-relu "$@" >> runs/stand-run49.log 2>&1 &
