#!/usr/bin/env bash
# Run 39: run 35 (the small-budget-sac preset + observation normalisation + a residual LayerNorm critic of one block,
# width 256, expansion 2, a 256 head) with the action at the critic's encoder input, as SimBa's critic has it
# (critic_encoder.action_input="encoder"; run 35's critic saw the action at its head only). Seed 0, 1 thread, fp32
# (this session's machine has no native bf16: see run37.sh).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo39 \
    --run-name humanoid-stand-s0-run39-simba-action-at-input > runs/stand-run39.log 2>&1 &
