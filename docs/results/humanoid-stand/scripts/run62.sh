#!/usr/bin/env bash
# Run 62: the small-budget-simba-narrow-e2 preset with MR.Q's reward scaling (reward_scale="auto": each batch's
# rewards divided by the replay buffer's mean absolute reward, at most 100x), seed 2, alone on the machine at 2 threads.
# Run 61 (the preset, seed 2) stayed at the floor to 800k: its task Q fell from 91 to 0.3 by 350k on rewards of
# ~0.01 per agent step, its learned entropy coefficient to 1e-4 by 50k (a critic flat in the action). The question:
# with the floor's rewards scaled ~70x (the critic's values ~1 / (1 - gamma) from the start), does the same seed
# leave the floor (the narrow preset's five seeds all did by 400k; e2's seeds 0 and 1 by 300k and 150k)?
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 --set 'reward_scale="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 2 --out runs/zoo62 \
    --run-name humanoid-stand-s2-run62-narrow-e2-rscale-2threads "$@" >> runs/stand-run62.log 2>&1 &
