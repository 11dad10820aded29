#!/usr/bin/env bash
# Ablations of RLAP-MOP on the cart-pole at the paper's settings (actor lr 2.5e-5, critic lr 1e-3),
# each one --set away from the default, all with the torch planner (the same NSGA-II as pymoo's,
# see tests/test_torch_planner.py) so that they fit this machine's time. Usage:
#   bash benchmarks/cartpole_ablations/run.sh [SEEDS] [EXTRA FLAGS...]   (e.g. --actor-lr 1e-4)
# Each variant writes benchmarks/cartpole_ablations/<prefix><name>/ (table.md, summary.json, ...).
# The warm_start variant (--set warm_start=true) is gone with that argument: its committed results (warm_start/,
# actor_lr_1e-4/warm_start/) predate this surface; commit 0ea2aa1 is the last whose code has the argument.
set -euo pipefail
seeds=${1:-10}
shift || true
prefix=${PREFIX:-}
# name:KEY=VALUE, the variant's one --set (none for the default). A planner_kwargs value replaces the YAML's
# whole mapping ({population_size: 50, n_generations: 20, n_candidates: 5}), so each spells all three.
variants=(
  "default:"
  "reward_raw:reward_transform=none"
  "reward_sigmoid:reward_transform=sigmoid"
  "lambda_off:msd_coef=0"
  "lambda_constant:msd_coef_growth=0"
  "lambda_decay:msd_coef_growth=-0.01"
  "generations_5:planner_kwargs={population_size: 50, n_generations: 5, n_candidates: 5}"
  "candidates_1:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 1}"
  "candidates_20:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 20}"
  "H_16:planned_batch_size=16"
  "H_256:planned_batch_size=256"
  "danger_0.6:danger_fraction=0.6"
  "danger_0.9:danger_fraction=0.9"
  "select_q:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 5, selection: q}"
  "select_primary:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 5, selection: primary}"
  "select_aggregate:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 5, selection: aggregate}"
  "select_knee:planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 5, selection: knee}"
)
only=${ONLY:-}
for variant in "${variants[@]}"; do
  name=${variant%%:*}
  setting=${variant#*:}
  if [[ -n "$only" && " $only " != *" $name "* ]]; then continue; fi
  flags=()
  if [[ -n "$setting" ]]; then flags=(--set "$setting"); fi
  python -m sb3_rlap.experiments.benchmark --env sb3_rlap/MOCartPole-v0 --algos rlap_mop --seeds "$seeds" --jobs 2 \
    --set planner=torch "${flags[@]}" "$@" --out "benchmarks/cartpole_ablations/${prefix}${name}"
done
