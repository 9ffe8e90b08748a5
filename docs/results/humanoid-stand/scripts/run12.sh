#!/usr/bin/env bash
# Run 12: the SAC-like levers together: tanh policy, pathwise beta 10, n-step 1, Polyak targets (0.005 every update).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=0.05 \
    --set reparam_weight=10.0 --set 'policy_kwargs={"squash_actions":true}' --steps 1000000 --threads 1 \
    --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo12 \
    --run-name humanoid-stand-s0-run12-tanh-reparam10-soft-n1 > runs/stand-run12.log 2>&1 &
