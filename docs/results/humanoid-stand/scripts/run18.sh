#!/usr/bin/env bash
# Run 18: run 14 again (run 11's recipe + the shipped SAC stand teacher as a KL objective, bound 0.1), 1 thread,
# fresh (run 14's checkpoints were lost with its machine), to see where the teacher-guided run goes past 150k
# control steps. Beside run 17; replaced run 15 at 400k.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set reparam_weight=1.0 \
    --set 'policy_kwargs={"squash_actions":true}' --set 'teachers={"stand":"teachers/zoo/humanoid-stand.zip"}' \
    --set teacher_epsilon=0.1 --steps 1000000 --threads 1 --eval-freq 25000 --checkpoint-freq 100000 --slim \
    --out runs/zoo18 --run-name humanoid-stand-s0-run18-tanh-stand-teacher > runs/stand-run18.log 2>&1 &
