#!/usr/bin/env bash
# Compare SB3 PPO with the paper's method (Sem+Adv-Aux) and its strongest baseline (Dreamer-Aug)
# under the paper's protocol: train on Town05/Town06 with source-town checkpoint selection,
# evaluate zero-shot on Town03/Town04, then build the tables with seed-paired tests.
#
#   BUDGET=paper SEEDS=2,3,4,5,6 JOBS=1 examples/compare_ppo_vs_dreamer.sh    # the paper's budget (GPU)
#   BUDGET=cpu   SEEDS=2,3        JOBS=2 examples/compare_ppo_vs_dreamer.sh    # a CPU-sized comparison
set -euo pipefail
BUDGET=${BUDGET:-cpu}
SEEDS=${SEEDS:-2,3}
JOBS=${JOBS:-2}
EPISODES=${EPISODES:-60}
OUT=${OUT:-runs/compare_${BUDGET}}
TOWN_GYM=${TOWN_GYM:-town-gym}

# resumable: rerunning skips finished runs and restarts broken ones from their last checkpoint
$TOWN_GYM sweep --algos ppo,dreamer_aug,sem_adv_aux --seeds "$SEEDS" --budget "$BUDGET" \
    --jobs "$JOBS" --episodes "$EPISODES" --out "$OUT"
# the privileged route follower as an upper bound
$TOWN_GYM sweep --algos follower --seeds 0 --episodes "$EPISODES" --out "$OUT"
$TOWN_GYM report "$OUT" --baseline dreamer_aug --baseline ppo --out "$OUT/report"
echo "tables: $OUT/report/report.md"
