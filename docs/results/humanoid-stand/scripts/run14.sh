#!/usr/bin/env bash
# Run 14: run 11 (tanh policy, pathwise beta 1) + the shipped SAC stand teacher as a KL objective (bound 0.1),
# its density taken before the tanh (both policies squash: the KL is exact and can reach 0).
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget --set learning_rate=3e-4 --set n_steps=3 \
    --set action_penalty_epsilon=null --set epsilon_mean=0.05 --set reparam_weight=1.0 \
    --set 'policy_kwargs={"squash_actions":true}' --set 'teachers={"stand":"teachers/zoo/humanoid-stand.zip"}' \
    --set teacher_epsilon=0.1 --steps 400000 --threads 2 --eval-freq 25000 --checkpoint-freq 100000 --slim \
    --out runs/zoo14 --run-name humanoid-stand-s0-run14-tanh-stand-teacher > runs/stand-run14.log 2>&1 &
