#!/usr/bin/env bash
# Run 15: run 11's recipe (tanh policy, pathwise step beta 1, no action penalty) plus SAC's entropy bonus in the
# pathwise step, alpha learned as SAC learns it (entropy_coef="auto": initial 1, target entropy -21), from scratch.
# 1 thread: measured here, one 2-thread run ~70 agent steps/s, one 1-thread run alone ~63, two 1-thread runs side by
# side ~57 each (114 in all): the update's matrices are too small for a second thread to pay, a second run does.
# Seed 1 of run 15: started 24 minutes after seed 0, beside it.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set reparam_weight=1.0 --set 'entropy_coef="auto"' \
    --set 'policy_kwargs={"squash_actions":true}' --steps 1000000 --threads 1 --eval-freq 50000 \
    --checkpoint-freq 100000 --slim --out runs/zoo15s1 --seed 1 --run-name humanoid-stand-s1-run15-tanh-entropy > runs/stand-run15-s1.log 2>&1 &
# Stopped at 100k control steps (7.32 +- 4.70) to give its core to run 16 (scripts/run16.sh).
