#!/usr/bin/env bash
# Run 23: "SAC's actor and critic inside MOMPO". Run 20 (soft target, learned entropy, n-step 1, Polyak 0.005 every
# update, two critics, MLP critic 256x256, raw observations, loose trust regions) with the two pieces of SAC it still
# lacked: a scalar critic learned by squared error (critic_type="scalar") and the task's policy step from the pathwise
# term alone (task_fit=false: no weighted fit of q_task; SAC's actor loss, beta 1, in reward units).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=1.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set task_fit=false \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"critic_type":"scalar","net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo23 \
    --run-name humanoid-stand-s0-run23-scalar-critic-pathwise-only > runs/stand-run23.log 2>&1 &
