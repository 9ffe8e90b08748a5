#!/usr/bin/env bash
# Run 45: run 40's configuration (the small-budget-simba preset at train_freq=1: one update per agent step, 0.5 per
# control step, twice the preset's replay ratio), seed 0, from scratch, 2 threads, uninterrupted where the sessions
# allow. Run 40 stopped at 150k on a slower machine with no replay buffer kept; this run checkpoints its buffer every
# 50k control steps, so it continues across sessions with the same command plus --resume (passed through "$@").
# Evidence for the lever: SimBa at 0.5 / 1 / 2 updates per agent step reads 286 / 493 / 626 at 500k (the project's
# HUMANOID_CPU.md notes), and run 37 (the MLP critic at train_freq=1) took off 100k earlier than run 26.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba --set train_freq=1 \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo45 \
    --run-name humanoid-stand-s0-run45-simba-train-freq1 "$@" >> runs/stand-run45.log 2>&1 &
