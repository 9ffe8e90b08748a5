#!/usr/bin/env bash
# Run 21: run 20 with a small initial alpha (auto_0.001: the soft Q is not inflated by the early entropy, which the
# symlog atoms, ~10% apart above 1, cannot resolve) and beta 3 (run 19, beta 10 without the soft target, over-estimated:
# Q 1.7 against a Monte Carlo return of 0.14 at 200k). Planned to 1M, stopped by hand for the end of the session.
# Run 19: "SAC inside MOMPO", the bisection run. Every piece of SB3's SAC (same update budget) that MOMPO has as an
# option, at once: tanh policy, pathwise step dominant (beta 10), learned entropy bonus, n-step 1, Polyak 0.005 every
# update, two critics, the paper's MLP critic over (state, action) at SAC's 256x256 (no state encoder), raw
# observations (no normalisation), trust regions too loose to bind (epsilon_mean = epsilon_stddev = 1). What is left of
# MPO: the E-step's weighted fit beside the pathwise step, the distributional critic, the bootstrap from N target-policy
# samples. If this does not learn where SAC does (37 at 400k control steps), the difference is in those.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=1 \
    --set tau=0.005 --set target_update_period=1 --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=3.0 --set 'entropy_coef="auto_0.001"' --set soft_target=true \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo21 \
    --run-name humanoid-stand-s0-run21-soft-target-alpha1e-3-beta3 > runs/stand-run21.log 2>&1 &
# Stopped at ~70k control steps (15k updates): the task critic's mean target Q 10.1 by 14.5k updates against at most ~2.5 for these rewards and bonus (over-estimation from the start: with alpha 1e-3 the pathwise step exploits the fresh critic at once); core given to run 22.
