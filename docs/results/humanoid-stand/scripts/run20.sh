#!/usr/bin/env bash
# Run 20: run 19 + soft_target=True (the entropy bonus also in the task critic's target, as SAC's soft Bellman backup).
# Run 19: "SAC inside MOMPO", the bisection run. Every piece of SB3's SAC (same update budget) that MOMPO has as an
# option, at once: tanh policy, pathwise step dominant (beta 10), learned entropy bonus, n-step 1, Polyak 0.005 every
# update, two critics, the paper's MLP critic over (state, action) at SAC's 256x256 (no state encoder), raw
# observations (no normalisation), trust regions too loose to bind (epsilon_mean = epsilon_stddev = 1). What is left of
# MPO: the E-step's weighted fit beside the pathwise step, the distributional critic, the bootstrap from N target-policy
# samples. If this does not learn where SAC does (37 at 400k control steps), the difference is in those.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=10.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 500000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo20 \
    --run-name humanoid-stand-s0-run20-sac-inside-mompo-soft-target > runs/stand-run20.log 2>&1 &
# 500k control steps reached (10.54 +- 5.65). Continued from its last checkpoint (the model alone: presets do not save
# the replay buffer, so the buffer is refilled for 5,000 agent steps first) to the end of the session:
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --steps 1000000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo20 --run-name humanoid-stand-s0-run20-sac-inside-mompo-soft-target \
    --resume > runs/stand-run20-resumed.log 2>&1 &
# Stopped at ~660k control steps (8.37 at 650k; 157.5k updates, 7,447 s of training in all) for the session's final test run.
