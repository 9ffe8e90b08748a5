#!/usr/bin/env bash
# Run 22: run 20 (SAC's pieces + the soft target, alpha learned from 1) with the preset's critic targets instead of
# SAC's: 3-step returns and hard copies every 100 updates (tau 1). Why: in run 20 the soft Q, inflated to ~160 by the
# early entropy (alpha ~1, H ~14 per step), deflates by gamma per ~200 updates under Polyak 0.005 (still 12 at 70k
# updates), and the symlog atoms (~10% apart above 1) cannot resolve small action differences at that level; with
# gamma^3 per 100 updates it should deflate ~6x faster. Planned to 1M, stopped by hand for the end of the session.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=1.0 \
    --set epsilon_stddev=1.0 --set reparam_weight=10.0 --set 'entropy_coef="auto"' --set soft_target=true \
    --set 'policy_kwargs={"squash_actions":true,"n_critics":2,"normalize_observations":false,"critic_encoder":null,"net_arch":{"pi":[256,256],"qf":[256,256]}}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 100000 --slim --out runs/zoo22 \
    --run-name humanoid-stand-s0-run22-soft-target-n3-hard-targets > runs/stand-run22.log 2>&1 &
# Stopped at ~330k control steps (7.23 at 300k; the critic over-estimates again after the soft Q deflated: Q 0.99 against a Monte Carlo return of 0.009 at 300k) to give its core to the session's final test run.
