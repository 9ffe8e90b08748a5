#!/usr/bin/env bash
# Run 36: the small-budget-sac preset with SAC's target entropy at half of -dim(A) (-10.5 for the humanoid's 21
# actions, as SimBa's SAC sets it), seed 1 (run 27: the preset's seed that stays on the floor), 1 thread, a probe
# to 400k control steps beside the 2-thread SAC reference run.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set target_entropy=-10.5 \
    --steps 400000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 1 --out runs/zoo36 \
    --run-name humanoid-stand-s1-run36-small-budget-sac-target-entropy-half > runs/stand-run36.log 2>&1 &
