#!/usr/bin/env bash
# Run 67: run 66's command (the small-budget-simba-narrow-e2 preset, seed 0, alone at 2 threads, the AVX-512 Zen 5 VM)
# with the critics' passes in bfloat16 where the CPU has it natively (bf16_critic and bf16_target "auto": bf16 on this
# VM, fp32 on the AVX2 ones). Its update timed 8.1-11.0 ms here against the e2 preset's 10.3-13.0 ms and SB3's SAC's
# 8.6-10.6 ms (docs/benchmarks.md): the <= 12 ms target with a margin on this VM. The question: does it learn
# humanoid-stand on seed 0 (>= 600 within 1M control steps and 2 hours) where run 66 (fp32) reached 548.0 at 1M?
cd /work/main && source .venv/bin/activate && export MUJOCO_GL=egl
mkdir -p runs
nohup python -m mompo_teachers.train humanoid-stand --preset small-budget-simba-narrow-e2 \
    --set 'bf16_critic="auto"' --set 'bf16_target="auto"' \
    --steps 1000000 --threads 2 --eval-freq 50000 --checkpoint-freq 50000 --slim --seed 0 --out runs/zoo67 \
    --run-name humanoid-stand-s0-run67-narrow-e2-bf16-2threads "$@" >> runs/stand-run67.log 2>&1 &
