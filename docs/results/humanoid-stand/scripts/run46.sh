#!/usr/bin/env bash
# Run 46: run 45's configuration (the small-budget-simba preset at train_freq=1, seed 0, 2 threads) with a narrower
# SimBa critic: the residual block at width 128 (expansion 4: 128 -> 512 -> 128, the action at its input) and a 128
# head, about the matrix-product work of SAC's 256x256 critics (update_speed.py's small-budget-simba-w128-e4-h128:
# 1.26x SAC's update against the preset's 2.05x, the seventeenth session). The question: does the preset's design at
# ~SAC's update cost keep run 45's learning, so that 1M control steps fit the 2-hour budget?
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba --set train_freq=1 \
    --set 'policy_kwargs={"critic_encoder":{"width":128,"blocks":1,"expansion":4,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[128]}}' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo46 \
    --run-name humanoid-stand-s0-run46-simba-w128-train-freq1 "$@" >> runs/stand-run46.log 2>&1 &
