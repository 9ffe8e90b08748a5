#!/usr/bin/env bash
# Run 11: run 9d's recipe with a tanh-squashed policy (squash_actions); the action penalty is moot (always 0) and off.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set reparam_weight=1.0 \
    --set 'policy_kwargs={"squash_actions":true}' --steps 600000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo11 --run-name humanoid-stand-s0-run11-tanh > runs/stand-run11.log 2>&1 &
