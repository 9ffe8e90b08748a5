#!/usr/bin/env bash
# Runs 47 and 48: the small-budget-simba-narrow preset (run 46's configuration by name) on seeds 1 and 2, side by
# side at 1 thread each (two seeds in the wall clock of ~1.3 two-thread runs: these small products gain little from
# a second thread), the same budget and checkpoints as run 46. The question: does the configuration that reached
# 865.5 at 1M on seed 0 learn on other seeds (run 41's preset reached 780.3 on seed 1, run 42's 119.2 on seed 2)?
# Their wall clock is not the 2-hour budget's (one core each, beside each other): run 46 gives that figure.
# Pass --resume to continue both from their latest checkpoints (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
for seed in 1 2; do
    run=$((46 + seed))
    nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
        --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed "$seed" \
        --out "runs/zoo$run" --run-name "humanoid-stand-s$seed-run$run-simba-narrow" "$@" \
        >> "runs/stand-run$run.log" 2>&1 &
done
