#!/usr/bin/env bash
# The committed benchmark runs (issue: reproduce the paper's comparisons), in the order they were run.
# benchmarks/cartpole_paper was run with the default pymoo planner:
#   sb3-rlap benchmark --env sb3_rlap/MOCartPole-v0 --seeds 10 --jobs 2 --out benchmarks/cartpole_paper
# The others use the torch planner backend (the same NSGA-II, validated against pymoo in
# tests/test_torch_planner.py) so that they fit this 2-core machine's time.
set -euo pipefail
bench() { python -m sb3_rlap.benchmark --seeds 10 --jobs 2 --set planner_backend=torch "$@"; }
bench --env sb3_rlap/MOCartPole-v0 --critic-lr 2.5e-5 --out benchmarks/cartpole_critic_lr_2.5e-5
bench --env sb3_rlap/MOCartPole-v0 --actor-lr 1e-4 --out benchmarks/cartpole_actor_lr_1e-4
bench --env sb3_rlap/Palpation-v0 --out benchmarks/palpation
