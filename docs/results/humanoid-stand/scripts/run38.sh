#!/usr/bin/env bash
# Run 38: run 35 (the small-budget-sac preset + observation normalisation + a SimBa critic: one residual LayerNorm
# block of width 256, expansion 2, then a 256 head per action) with SAC's target entropy at -dim(A)/2 = -10.5 (run
# 36's option), to hold up the entropy coefficient that collapsed in run 35. Seed 0, 1 thread, fp32 (see run37.sh).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set target_entropy=-10.5 --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo38 \
    --run-name humanoid-stand-s0-run38-simba-exp2-target-entropy-half > runs/stand-run38.log 2>&1 &
