#!/usr/bin/env bash
# Run 42: run 39 (observation normalisation + a residual LayerNorm critic of one block, width 256, expansion 2, the
# action at its encoder input, a 256 head; the preset's train_freq=2) with seed 2, the third seed (the preset on
# seed 2, run 31, left the floor at 550k and reached 356.4 at 1M). 1 thread, fp32 (~85 ms per update beside
# another 1-thread run on the eleventh session's machine, ~56 ms alone with --threads 2 as the last argument). It
# continues across sessions from its checkpoints, now with the latest replay buffer beside each (the same command
# with --resume, passed through "$@").
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2,"action_input":"encoder"},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --set bf16_target=false --set bf16_critic=false \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo42 \
    --run-name humanoid-stand-s2-run42-simba-action-at-input "$@" >> runs/stand-run42.log 2>&1 &
