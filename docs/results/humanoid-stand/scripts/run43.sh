#!/usr/bin/env bash
# Run 43: the small-budget-simba preset (run 39's configuration) with one critic in place of two
# (policy_kwargs.n_critics=1: no clipped double Q; SimBa's SAC drops it on tasks without termination,
# SonyResearch/simba configs/agent/sac_simba.yaml critic_use_cdq = env.episodic = false), seed 0. Runs 30 and 34
# lost the take-off with less early optimism (3-step returns, alpha from 0.01); the minimum over two critics is a
# pessimism this run removes. One critic also halves the critic's share of the update.
# 1 thread (beside run 44 on the other core); continue with the same command plus --resume (passed through "$@"; a
# later --threads wins).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba --set 'policy_kwargs={"n_critics":1}' \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo43 \
    --run-name humanoid-stand-s0-run43-simba-one-critic "$@" >> runs/stand-run43.log 2>&1 &
