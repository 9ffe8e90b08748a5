#!/usr/bin/env bash
# Run 39 continued: from its last slim checkpoint (500k env steps, 250k agent steps; no replay buffer, so the
# trainer refills 5,000 agent steps before it updates again) to 1M env steps. Same command with --resume.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo39 \
    --run-name humanoid-stand-s0-run39-simba-action-at-input --resume > runs/stand-run39-resume.log 2>&1 &
