#!/usr/bin/env bash
# Run 55: the small-budget-simba-narrow preset on seed 3 (a fourth seed), alone on the machine at 2 threads (runs 49,
# 50 and 52's conditions, which gave seeds 0, 2 and 1 their 2-hour figures), started in the twenty-eighth session.
# The question: seed 3's return at the 2-hour mark under the budget's own conditions. A 1M run takes 3-4 h here, more
# than a session, and checkpoints live on the VM only: run 54 (seed 2 again, to carry it to 1M) went with its VM.
# Pass --resume to continue from the latest checkpoint (model + replay buffer) if a session ended mid-run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 3 --out runs/zoo55 \
    --run-name humanoid-stand-s3-run55-simba-narrow-2threads "$@" >> runs/stand-run55.log 2>&1 &
