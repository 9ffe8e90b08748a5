#!/usr/bin/env bash
# Run 63: run 62's command (the small-budget-simba-narrow-e2 preset with reward_scale="auto", seed 2, alone on the
# machine at 2 threads) with the corrected "auto": at each new read of the buffer's scale the critics' outputs
# (online and target), the task temperature and the entropy coefficient move by new / old, so no value changes in
# reward units (run 62's first version let the critic carry the old scale into its bootstrap: its task Q in reward
# units was ~1.7x an unscaled run's at the same return while the scale fell 20x). The question: does seed 2 still
# leave the floor (run 62: at 200k control steps; run 61, no scaling: at the floor to 800k), and without run 62's
# three falls back to the floor (450k, 500k, 750k)?
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo63 \
    --run-name humanoid-stand-s2-run63-narrow-e2-rscale-2threads "$@" >> runs/stand-run63.log 2>&1 &
