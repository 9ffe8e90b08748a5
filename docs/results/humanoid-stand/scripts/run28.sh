#!/usr/bin/env bash
# Run 28: run 26, i.e. the small-budget-sac preset, with SimBa's two pieces (../shared/HUMANOID_CPU.md, items 1 and 3):
# running observation normalisation inside the model (normalize_observations) and each critic the state-encoding
# residual LayerNorm critic (critic_encoder: 2 blocks of width 256, expansion 4; head qf=[256]), as in small-budget.
# Seed 0, a short budget (the session's remaining time).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":2,"expansion":4},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --steps 400000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo28 \
    --run-name humanoid-stand-s0-run28-sac-update-simba-critic-obs-norm > runs/stand-run28.log 2>&1 &
