#!/usr/bin/env bash
# Run 64: run 63's command (the small-budget-simba-narrow-e2 preset with the corrected reward_scale="auto", alone on
# the machine at 2 threads) on seed 0, the seed where the preset alone (run 59) reached 703.9 at 700k control steps
# (1.55 h). Runs 62-63 showed the scaling takes seed 2 off the reward floor, where the preset alone stayed (run 61);
# the question here is the other half of making it a preset lever: does it cost the seed that already learns?
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo64 \
    --run-name humanoid-stand-s0-run64-narrow-e2-rscale-2threads "$@" >> runs/stand-run64.log 2>&1 &
