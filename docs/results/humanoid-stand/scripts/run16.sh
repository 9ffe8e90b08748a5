#!/usr/bin/env bash
# Run 16: run 15 (tanh, pathwise step, learned SAC entropy bonus) with a 20x looser stddev trust region
# (epsilon_stddev 1e-4 against 5e-6), so the stddev can follow the entropy bonus as SAC's does. Beside run 15, 1 thread each.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set epsilon_stddev=1e-4 --set reparam_weight=1.0 \
    --set 'entropy_coef="auto"' --set 'policy_kwargs={"squash_actions":true}' --steps 1000000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo16 --run-name humanoid-stand-s0-run16-tanh-entropy-epsstd1e-4 > runs/stand-run16.log 2>&1 &
