#!/usr/bin/env bash
# Run 17: run 15 (tanh policy, pathwise step beta 1, learned SAC entropy bonus) with a 20x looser stddev trust
# region (epsilon_stddev 1e-4 against the paper's 5e-6). In run 15 the bonus raised the pre-tanh stddev from 0.5 to
# 0.87 while alpha was large, and the paper's stddev bound then held it there (0.866-0.880 to 300k control steps)
# after alpha had decayed: the policy could lower its action noise only by pushing its means into the tanh's flat
# ends (48-86% saturated from 150k). With this bound the stddev can follow the entropy target as SAC's does.
# Beside run 15, 1 thread each; replaced run 16 (scripts/run16.sh) at 100k control steps.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set epsilon_stddev=1e-4 --set reparam_weight=1.0 \
    --set 'entropy_coef="auto"' --set 'policy_kwargs={"squash_actions":true}' --steps 1000000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo17 --run-name humanoid-stand-s0-run17-tanh-entropy-epsstd1e-4 > runs/stand-run17.log 2>&1 &
