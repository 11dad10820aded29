#!/usr/bin/env bash
# Every committed benchmark run (issue: reproduce the paper's comparisons), in the order they were run:
#   bash benchmarks/run_all.sh
# The cart-pole at the paper's settings uses the default pymoo planner; the other runs use the torch
# planner backend (the same NSGA-II, validated against pymoo in tests/test_torch_planner.py) so that
# everything fits this 2-core machine's time (about 110 minutes).
set -euo pipefail
# --set planning=paper: these results are the paper's algorithm (RLAP's default became planning="guarded", issue 19).
bench() { python -m sb3_rlap.experiments.benchmark --seeds 10 --jobs 2 --set planning=paper "$@"; }
bench --set planner=torch --env sb3_rlap/MOCartPole-v0 --critic-lr 2.5e-5 --out benchmarks/cartpole_critic_lr_2.5e-5
bench --set planner=torch --env sb3_rlap/MOCartPole-v0 --actor-lr 1e-4 --out benchmarks/cartpole_actor_lr_1e-4
bench --set planner=torch --env sb3_rlap/Palpation-v0 --out benchmarks/palpation
bench --env sb3_rlap/MOCartPole-v0 --out benchmarks/cartpole_paper
# RLAP-MOP ablations (benchmarks/cartpole_ablations/summary.md): 10 seeds for the reward-model target,
# the lambda schedule, H and the danger fraction; 5 for the rest. The warm start's rows (warm_start=true) are gone
# with that argument: their committed results predate this surface; commit 0ea2aa1 is the last with the argument.
ablate=benchmarks/cartpole_ablations/run.sh
ONLY="default reward_raw reward_sigmoid lambda_off lambda_constant lambda_decay H_16 danger_0.9" bash $ablate 10
ONLY="generations_5 candidates_1 candidates_20 H_256 danger_0.6 select_q select_primary select_aggregate select_knee" \
  bash $ablate 5
PREFIX=actor_lr_1e-4/ ONLY="default reward_raw reward_sigmoid lambda_off lambda_constant H_16 danger_0.9" \
  bash $ablate 10 --actor-lr 1e-4
bench --algos rlap_mop --set planner=torch --set planned_batch_size=16 --env sb3_rlap/Palpation-v0 \
  --out benchmarks/palpation_ablations/H_16
python benchmarks/cartpole_ablations/summarize.py
# Palpation with observations scaled by the task's bounds (README: why palpation's SR is 0).
bench --set planner=torch --env sb3_rlap/Palpation-v0 \
  --set env_wrapper=sb3_rlap.common.wrappers.BoundsScaledObservation --out benchmarks/palpation_scaled_obs
