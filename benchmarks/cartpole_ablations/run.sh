#!/usr/bin/env bash
# Ablations of RLAP-MOP on the cart-pole at the paper's settings (actor lr 2.5e-5, critic lr 1e-3),
# each one flag away from the default, all with the torch planner backend (the same NSGA-II as
# pymoo's, see tests/test_torch_planner.py) so that they fit this machine's time. Usage:
#   bash benchmarks/cartpole_ablations/run.sh [SEEDS] [EXTRA FLAGS...]   (e.g. --actor-lr 1e-4)
# Each variant writes benchmarks/cartpole_ablations/<prefix><name>/ (table.md, summary.json, ...).
set -euo pipefail
seeds=${1:-10}
shift || true
prefix=${PREFIX:-}
variants=(
  "default:"
  "reward_raw:--set reward_transform=none"
  "reward_sigmoid:--set reward_transform=sigmoid"
  "lambda_off:--set msd_coef=0"
  "lambda_constant:--set msd_coef_growth=0"
  "lambda_decay:--set msd_coef_growth=-0.01"
  "generations_5:--set n_generations=5"
  "candidates_1:--set n_candidates=1"
  "candidates_20:--set n_candidates=20"
  "H_16:--set planned_batch_size=16"
  "H_256:--set planned_batch_size=256"
  "danger_0.6:--set danger_fraction=0.6"
  "danger_0.9:--set danger_fraction=0.9"
  "warm_start:--set warm_start=true"
  "select_q:--set selection=q"
  "select_primary:--set selection=primary"
  "select_aggregate:--set selection=aggregate"
  "select_knee:--set selection=knee"
)
only=${ONLY:-}
for variant in "${variants[@]}"; do
  name=${variant%%:*}
  flags=${variant#*:}
  if [[ -n "$only" && " $only " != *" $name "* ]]; then continue; fi
  # shellcheck disable=SC2086
  python -m sb3_rlap.experiments.benchmark --env sb3_rlap/MOCartPole-v0 --algos rlap_mop --seeds "$seeds" --jobs 2 \
    --set planner_backend=torch $flags "$@" --out "benchmarks/cartpole_ablations/${prefix}${name}"
done
