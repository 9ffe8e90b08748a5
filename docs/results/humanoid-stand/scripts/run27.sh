#!/usr/bin/env bash
# Run 27: run 26 with seed 1 (--seed 1).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=1.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set task_fit=false --set 'bootstrap_policy="online"' --set n_action_samples=2 \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"critic_type":"scalar","torso":"relu","actor_heads":"sac","net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 1 --out runs/zoo27 \
    --run-name humanoid-stand-s1-run27-sac-networks-online-bootstrap > runs/stand-run27.log 2>&1 &
