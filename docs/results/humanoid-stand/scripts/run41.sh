#!/usr/bin/env bash
# Run 41: run 39 (observation normalisation + a residual LayerNorm critic of one block, width 256, expansion 2, the
# action at its encoder input, a 256 head; the preset's train_freq=2) with seed 1, the preset's seed that stayed at
# random level to 1M (run 27). 1 thread, fp32. ~4.3 h to 1M on the ninth/tenth sessions' machine: it continues across
# sessions from its slim checkpoints (the same command with --resume, passed through "$@").
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 1 --out runs/zoo41 \
    --run-name humanoid-stand-s1-run41-simba-action-at-input "$@" > runs/stand-run41.log 2>&1 &
