#!/usr/bin/env bash
# Run 39b: run 39's resume from its 500k checkpoint (250k agent steps, no replay buffer) repeated with the refill
# acting with the policy (warmup_actions="policy", what --resume now sets) instead of uniform random actions, to the
# next evaluation (550k). The run folder holds a copy of run 39's 500k checkpoint and its eval.csv rows to 500k.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
R=runs/humanoid-stand-s0-run39b-policy-refill
if [ ! -d "$R/checkpoints" ]; then
    mkdir -p "$R/checkpoints"
    cp runs/humanoid-stand-s0-run39-simba-action-at-input/checkpoints/teacher_250000_steps.zip "$R/checkpoints/"
    head -n 11 runs/humanoid-stand-s0-run39-simba-action-at-input/eval.csv > "$R/eval.csv"
fi
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 550000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo39b \
    --run-name humanoid-stand-s0-run39b-policy-refill --resume > runs/stand-run39b.log 2>&1 &
