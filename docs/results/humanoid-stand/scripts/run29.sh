#!/usr/bin/env bash
# Run 29: run 26's bootstrap on run 23's networks: the small-budget-sac preset with the paper's torso and heads
# (torso="layernorm", actor_heads="mpo"), i.e. run 23 + bootstrap_policy="online" + n_action_samples=2.
# The networks' part of the ablation (run 25: the networks without the bootstrap). Seed 0, a short budget.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"torso":"layernorm","actor_heads":"mpo"}' \
    --steps 300000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo29 \
    --run-name humanoid-stand-s0-run29-online-bootstrap-paper-networks > runs/stand-run29.log 2>&1 &
