#!/usr/bin/env bash
# Run 44: run 43 (small-budget-simba + SimBa's temperature settings: alpha from 0.01, target entropy -10.5) with
# one critic in place of two (n_critics=1: no clipped double Q, as SimBa's SAC for tasks without termination,
# critic_use_cdq = env.episodic = false), seed 0. One critic also halves the critic's share of the update.
# 1 thread (beside run 43 on the other core); continue with the same command plus --resume (passed through "$@").
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba \
    --set 'entropy_coef="auto_0.01"' --set target_entropy=-10.5 --set 'policy_kwargs={"n_critics":1}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo44 \
    --run-name humanoid-stand-s0-run44-simba-temperature-one-critic "$@" >> runs/stand-run44.log 2>&1 &
