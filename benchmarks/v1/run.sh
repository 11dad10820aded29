#!/usr/bin/env bash
# The paper's comparisons on the calibrated cart-pole v1 (issue 12), in the order they were run:
#   bash benchmarks/v1/run.sh
# Torch planner backend throughout (the same NSGA-II and GA as pymoo's, tests/test_torch_planner.py), so
# that 30 seeds fit this 2-core machine; every run is also evaluated with planning at inference.
set -euo pipefail
# --set planning=paper: these results are the paper's algorithm (RLAP's default became planning="guarded", issue 19).
bench() { python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-plan --eval-freq 600 --set planning=paper "$@"; }
v1=sb3_rlap/MOCartPole-v1
bench --env $v1 --seeds 30 --set planner=torch --out benchmarks/v1/cartpole_paper
# RLAP-MOP on TD3 and SAC against SB3's own (issue 13); their YAML entries use the torch planner.
bench --env $v1 --seeds 10 --algos td3 rlap_mop_td3 sac rlap_mop_sac --out benchmarks/v1/cartpole_td3_sac
# The paper's second setting (DDPG and RLAP-MOP first; RLAP-SOP added into the same folder a session later).
bench --env $v1 --seeds 30 --algos ddpg rlap_sop rlap_mop --set planner=torch --critic-lr 2.5e-5 \
  --out benchmarks/v1/cartpole_critic_lr_2.5e-5
# Fig. 6: RLAP-MOP's selection rules, seeds 0-9 (q_then_primary, the default, is in cartpole_paper). The
# planner_kwargs value replaces the YAML's whole mapping, so it spells the YAML's three settings beside the rule.
for rule in q aggregate primary knee; do
  bench --env $v1 --seeds 10 --algos rlap_mop --set planner=torch \
    --set "planner_kwargs={population_size: 50, n_generations: 20, n_candidates: 5, selection: $rule}" \
    --out benchmarks/v1/selection/$rule
done
# Where the planner's actions went (README of docs/results.md).
python benchmarks/cartpole_diagnosis.py --env $v1 --seeds 3 --out benchmarks/v1/cartpole_diagnosis.json \
  > benchmarks/v1/cartpole_diagnosis_result.txt
python benchmarks/cartpole_diagnosis.py --env sb3_rlap/MOCartPole-v0 --seeds 3 \
  > benchmarks/v1/cartpole_diagnosis_v0_comparison.txt
python benchmarks/v1/selection/summarize.py > benchmarks/v1/selection/summary.md
# Palpation-v1 (the calibration's closest candidate), 20 seeds; Fig. 5 on it; where its training episodes fail.
bench --env sb3_rlap/Palpation-v1 --seeds 20 --algos ddpg rlap_sop rlap_mop --set planner=torch \
  --eval-freq 1000 --out benchmarks/v1/palpation
python examples/palpation_extendibility.py --planner torch --out benchmarks/v1/palpation_extendibility
python benchmarks/palpation_diagnosis.py --seeds 3 --out benchmarks/v1/palpation_diagnosis.json \
  > benchmarks/v1/palpation_diagnosis_result.txt
# InvertedPendulum-v5 with the wrapper (docs/own_env.md's settings, benchmarks/own_env/inverted_pendulum.yml),
# 30 seeds, for issue 19's confirmation; the audit on (copy_env copies MuJoCo's simulator state).
bench --env InvertedPendulum-v5 --seeds 30 --algos ddpg rlap_mop --hyperparams benchmarks/own_env/inverted_pendulum.yml \
  --eval-freq 2500 --eval-episodes 10 --audit-freq 1000 --out benchmarks/v1/inverted_pendulum
