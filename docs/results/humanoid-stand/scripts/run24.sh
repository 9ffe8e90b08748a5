#!/usr/bin/env bash
# Run 24: run 20 with the scalar critic (critic_type="scalar", squared error) and nothing else changed: the task's
# weighted fit stays (task_fit true), beside the pathwise step (beta 10). Against run 23 it measures the fit's effect
# once the critic is SAC's.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=10.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"critic_type":"scalar","net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo24 \
    --run-name humanoid-stand-s0-run24-scalar-critic > runs/stand-run24.log 2>&1 &
