#!/usr/bin/env bash
# Run 40: the two levers of runs 37 and 39 together: run 39's critic (observation normalisation + a residual LayerNorm
# critic of one block, width 256, expansion 2, the action at its encoder input, a 256 head) at run 37's replay ratio
# (train_freq=1: one update per agent step, 0.5 per control step). Seed 0, 1 thread, fp32 (no native bf16 here).
# ~56 ms per agent step on this machine: 1M control steps take ~8 h, so it continues across sessions from its slim
# checkpoints (run40-resume.sh: the same command with --resume; the refill acts with the policy).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac --set train_freq=1 \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo40 \
    --run-name humanoid-stand-s0-run40-simba-action-at-input-train-freq1 "$@" > runs/stand-run40.log 2>&1 &
