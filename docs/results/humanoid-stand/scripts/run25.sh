#!/usr/bin/env bash
# Run 25: run 23 (SAC's critic and actor loss inside MOMPO) with SAC's networks too: ReLU MLP torsos for the actor
# and both critics (torso="relu", in place of Linear -> LayerNorm -> tanh, ELU) and SB3 SAC's actor heads
# (actor_heads="sac": default init, log-stddev clipped to [-20, 2], in place of a small-init mean and a softplus stddev).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=1.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set task_fit=false \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"critic_type":"scalar","torso":"relu","actor_heads":"sac","net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo25 \
    --run-name humanoid-stand-s0-run25-sac-networks > runs/stand-run25.log 2>&1 &
