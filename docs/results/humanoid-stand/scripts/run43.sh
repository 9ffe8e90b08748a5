#!/usr/bin/env bash
# Run 43: the small-budget-simba preset (run 39's configuration) with SimBa's temperature settings
# (SonyResearch/simba configs/agent/sac_simba.yaml: temp_initial_value 0.01, target entropy -0.5 x action_dim =
# -10.5), seed 0. Run 39 started alpha at 1 (SB3's "auto"), and its soft Q carried that early entropy bonus (148 at
# 50k control steps against a Monte Carlo return of 0.07) for ~300k control steps before the take-off at 400k.
# 1 thread (beside run 44 on the other core); continue with the same command plus --resume (passed through "$@"; a
# later --threads wins).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba \
    --set 'entropy_coef="auto_0.01"' --set target_entropy=-10.5 \
    --steps 1000000 --threads 1 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo43 \
    --run-name humanoid-stand-s0-run43-simba-temperature "$@" >> runs/stand-run43.log 2>&1 &
