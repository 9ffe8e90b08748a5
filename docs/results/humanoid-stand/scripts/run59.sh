#!/usr/bin/env bash
# Run 59: the small-budget-simba-narrow preset (run 46's configuration, seed 0) with the residual block's expansion
# 4 -> 2 (128 -> 256 -> 128 in place of 128 -> 512 -> 128), alone on the machine at 2 threads. That critic does about
# SB3's SAC critics' matrix-product work (0.84 GFLOP per update against the preset's 1.31; SAC 0.79), and its update
# timed 1.00x SAC's against the preset's 1.27x (update_speed.py's small-budget-simba-w128-e2-h128, twentieth session):
# the cheapest two-critic form of the design whose learning was not measured. The question: does it learn seed 0 as
# run 46 did (563.8 at the 2-hour mark, 672.1 at 550k control steps), so that a preset at SAC's update cost reaches
# >= 600 within 2 hours? It ran to 1M in 2.21 h (thirty-third session); now the small-budget-simba-narrow-e2 preset.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --set 'policy_kwargs={"critic_encoder":{"width":128,"blocks":1,"expansion":2,"action_input":"encoder"}}' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo59 \
    --run-name humanoid-stand-s0-run59-simba-w128-e2-2threads "$@" >> runs/stand-run59.log 2>&1 &
