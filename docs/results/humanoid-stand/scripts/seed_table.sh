#!/usr/bin/env bash
# The humanoid issue's targets for every seed of the narrow presets (and runs 62-65: e2 with reward scaling; run 66: e2 on seed 0 on the Zen 5 VM; runs 67-68: the e2 and narrow presets in bf16 on seed 0 there; run 69: the narrow preset on seed 0 there; run 70: e2 with reward scaling, the small-budget-simba-narrow-e2-rscale preset, on seed 0 there), read off the committed eval CSVs (the table
# "Every seed at a glance" in docs/humanoid.md): the last evaluation inside 2 hours, the first >= 600, the one at 1M
# control steps and the best. All alone at 2 threads; run 46 (seed 0 to 1M) had the update before the nineteenth
# session's faster ReLU, on a slower day; run 49 repeats its evaluations to 550k with the faster update.
cd "$(dirname "$0")/../../../.." && D=docs/results/humanoid-stand
exec "${PYTHON:-.venv/bin/python}" examples/plot_curves.py --table --runs \
    $D/eval_run49-simba-narrow-sign-relu_s0.csv $D/eval_run46-simba-w128-train-freq1_s0.csv \
    $D/eval_run52-simba-narrow-2threads_s1.csv $D/eval_run56-simba-narrow-2threads_s2.csv \
    $D/eval_run55-simba-narrow-2threads_s3.csv $D/eval_run58-simba-narrow-2threads_s4.csv \
    $D/eval_run59-simba-narrow-e2-2threads_s0.csv $D/eval_run60-simba-narrow-e2-2threads_s1.csv \
    $D/eval_run61-simba-narrow-e2-2threads_s2.csv $D/eval_run62-simba-narrow-e2-rscale-2threads_s2.csv \
    $D/eval_run63-simba-narrow-e2-rscale2-2threads_s2.csv \
    $D/eval_run64-simba-narrow-e2-rscale2-2threads_s0.csv $D/eval_run65-simba-narrow-e2-rscale2-2threads_s1.csv \
    $D/eval_run66-simba-narrow-e2-2threads_s0.csv $D/eval_run67-simba-narrow-e2-bf16-2threads_s0.csv \
    $D/eval_run68-simba-narrow-bf16-2threads_s0.csv $D/eval_run69-simba-narrow-2threads_s0.csv \
    $D/eval_run70-simba-narrow-e2-rscale-2threads_s0.csv "$@" --labels \
    "\`small-budget-simba-narrow\`, seed 0 (run 49)" "\`small-budget-simba-narrow\`, seed 0 (run 46: the older update, a slower day)" \
    "\`small-budget-simba-narrow\`, seed 1 (run 52)" "\`small-budget-simba-narrow\`, seed 2 (run 56)" \
    "\`small-budget-simba-narrow\`, seed 3 (run 55)" "\`small-budget-simba-narrow\`, seed 4 (run 58)" \
    "\`small-budget-simba-narrow-e2\`, seed 0 (run 59)" "\`small-budget-simba-narrow-e2\`, seed 1 (run 60)" \
    "\`small-budget-simba-narrow-e2\`, seed 2 (run 61)" \
    "\`small-budget-simba-narrow-e2\` + \`reward_scale=\"auto\"\` (first version), seed 2 (run 62)" \
    "\`small-budget-simba-narrow-e2\` + \`reward_scale=\"auto\"\` (corrected), seed 2 (run 63)" \
    "\`small-budget-simba-narrow-e2\` + \`reward_scale=\"auto\"\` (corrected), seed 0 (run 64)" \
    "\`small-budget-simba-narrow-e2\` + \`reward_scale=\"auto\"\` (corrected), seed 1 (run 65)" \
    "\`small-budget-simba-narrow-e2\`, seed 0 (run 66: the AVX-512 Zen 5 VM)" \
    "\`small-budget-simba-narrow-e2\` in bf16, seed 0 (run 67: the Zen 5 VM)" \
    "\`small-budget-simba-narrow\` in bf16, seed 0 (run 68: the Zen 5 VM)" \
    "\`small-budget-simba-narrow\`, seed 0 (run 69: the Zen 5 VM)" \
    "\`small-budget-simba-narrow-e2-rscale\` (e2 + \`reward_scale=\"auto\"\`), seed 0 (run 70: the Zen 5 VM)"
