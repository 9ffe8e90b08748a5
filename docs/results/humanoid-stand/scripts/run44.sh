#!/usr/bin/env bash
# Run 44: run 43 (small-budget-simba with one critic) at twice the replay ratio (train_freq=1: one update per
# agent step, 0.5 per control step, the published small-budget ratio of SimbaV2 UTD 1 and MR.Q; run 37 showed it
# moves the take-off earlier on the MLP critic), seed 0. Against run 40 (the same with two critics, stopped at
# 150k) it isolates the clipped double Q at this ratio.
# 1 thread (beside run 43 on the other core); continue with the same command plus --resume (passed through "$@").
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba --set 'policy_kwargs={"n_critics":1}' \
    --set train_freq=1 \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo44 \
    --run-name humanoid-stand-s0-run44-simba-one-critic-train-freq1 "$@" >> runs/stand-run44.log 2>&1 &
