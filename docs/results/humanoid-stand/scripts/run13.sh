#!/usr/bin/env bash
# Run 13: run 12 (tanh, pathwise beta 10, n-step 1, Polyak 0.005) + two critics, the lower one's Q (SAC's clipped double Q).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=0.05 \
    --set reparam_weight=10.0 --set 'policy_kwargs={"squash_actions":true,"n_critics":2}' --steps 1000000 --threads 1 \
    --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo13 \
    --run-name humanoid-stand-s0-run13-tanh-reparam10-soft-n1-twin > runs/stand-run13.log 2>&1 &
