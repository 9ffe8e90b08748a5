#!/usr/bin/env bash
# Run 56: the small-budget-simba-narrow preset on seed 2 again, alone on the machine at 2 threads (runs 50 and 53's
# command), started in the thirtieth session. The question: seed 2's return at 1M control steps, never measured (run
# 53's and run 54's checkpoints went with their VMs). A 1M run takes ~3 h here, more than a session: the run is
# stopped by hand after an evaluation before the session ends and continued from its checkpoint (model + replay
# buffer, on this VM only) in the next one with --resume, if the VM survives (it did from the twenty-ninth session to
# the thirtieth, which carried run 55 to 1M).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo56 \
    --run-name humanoid-stand-s2-run56-simba-narrow-2threads "$@" >> runs/stand-run56.log 2>&1 &
