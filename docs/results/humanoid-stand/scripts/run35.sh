#!/usr/bin/env bash
# Run 35: the small-budget-sac preset with SimBa's two pieces (running observation normalisation, and a critic that
# encodes the state once with one residual LayerNorm block of width 256, expansion 2, then a 256 head per action:
# update_speed.py's small-budget-sac-simba-exp2), seed 0, 2 threads, alone on the machine.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-sac \
    --set 'policy_kwargs={"normalize_observations":true,"critic_encoder":{"width":256,"blocks":1,"expansion":2},"net_arch":{"pi":[256,256],"qf":[256]}}' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 100000 --slim --seed 0 --out runs/zoo35 \
    --run-name humanoid-stand-s0-run35-small-budget-sac-simba-exp2 > runs/stand-run35.log 2>&1 &
