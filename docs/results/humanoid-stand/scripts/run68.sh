#!/usr/bin/env bash
# Run 68: the small-budget-simba-narrow preset (run 49's configuration: seed 0 reached 672.1 at 550k control steps on
# an earlier AVX-512 VM) with the critics' passes in bfloat16 where the CPU has it natively (bf16_critic and
# bf16_target "auto"), seed 0, alone at 2 threads, on the AVX-512 Zen 5 VM. There the narrow preset's fp32 update
# timed 11.5-13.7 ms (over the 12 ms target as often as not) and this form's 9.6-12.6 ms (docs/benchmarks.md). Run 67
# (the e2 preset in bf16, seed 0) was still at the reward floor at 400k control steps and was stopped there for it.
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow \
    --set 'bf16_critic="auto"' --set 'bf16_target="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo68 \
    --run-name humanoid-stand-s0-run68-narrow-bf16-2threads "$@" >> runs/stand-run68.log 2>&1 &
