#!/usr/bin/env bash
# RESULTS.md row 5, the sparse panel (stand_margin = upright_margin = 0): the humanoid-stand-stand-teacher figure's
# "stand teacher" (epsilon_teacher 0.1) and "no teacher" settings, seed 0, side by side at 1 thread each (twenty-sixth
# session, 2026-12-22). Each trial's eval.csv is flushed at every evaluation; a trial stopped by hand has no result.json
# (it does not enter the figure's aggregates) and its eval.csv is the record.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
for setting in "stand teacher" "no teacher"; do
    tag=$(echo "$setting" | tr ' ' '-')
    nohup python -m mompo_sb3.experiments run humanoid-stand-stand-teacher --setting "$setting" \
        --grid 'teacher_epsilon=[0.1]' --grid 'env.stand_margin=[0.0]' --grid 'env.upright_margin=[0.0]' \
        --seeds 1 --steps 600000 --eval-every 50000 --no-ray --threads 1 --out "runs/exp-sparse-$tag" \
        > "runs/exp-sparse-$tag.log" 2>&1 &
done
