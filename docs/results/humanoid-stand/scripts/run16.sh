#!/usr/bin/env bash
# Run 16: run 15 (tanh policy, pathwise step beta 1, learned SAC entropy bonus) with the task's KL bound 0.01
# instead of the paper's 0.1: while the Q spread between the N samples is mostly noise (the task temperature
# falls to ~2e-4), a smaller bound keeps the E-step's weights near uniform, so the weighted likelihood chases
# less noise and the pathwise step leads. Beside run 15 (1 thread each); seed 1 of run 15 was stopped at 100k
# control steps (7.3 +- 4.7) to give it the core.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set reparam_weight=1.0 --set 'entropy_coef="auto"' \
    --set epsilon=0.01 --set 'policy_kwargs={"squash_actions":true}' --steps 1000000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo16 --run-name humanoid-stand-s0-run16-tanh-entropy-eps0.01 > runs/stand-run16.log 2>&1 &
# Stopped at 100k control steps (7.41 +- 2.16) to give its core to run 17 (scripts/run17.sh).
