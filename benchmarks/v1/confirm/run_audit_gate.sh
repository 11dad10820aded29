#!/usr/bin/env bash
# Issue 19's confirmation, on the report seeds, of the audit-gated imitation (the planning study's phase e,
# benchmarks/v1/study/CHOICE.md), frozen on the tuning seeds before these ran. Only it runs here: DDPG and the
# paper's RLAP-MOP are the committed runs of benchmarks/v1/*, benchmarks/v2/palpation and
# benchmarks/v1/inverted_pendulum (same seeds, settings and start states), compared by
# benchmarks/v1/study/summarize.py --rows (docs/results.md). Resumable; in the order of what the targets need.
#   bash benchmarks/v1/confirm/run_audit_gate.sh
set -euo pipefail
out=${CONFIRM_OUT:-benchmarks/v1/confirm/audit_gate}
bench() {
  python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-plan --audit-freq 1000 --audit-gate \
    --set planning=paper ${STALE:-} "$@"
}
v1=sb3_rlap/MOCartPole-v1
bench --env $v1 --seeds 30 --algos rlap_mop --set planner_backend=torch --eval-freq 600 --out $out/cartpole_paper
bench --env sb3_rlap/Palpation-v1 --seeds 20 --algos rlap_mop --set planner_backend=torch --eval-freq 1000 \
  --out $out/palpation
bench --env sb3_rlap/Palpation-v2 --seeds 20 --algos rlap_mop --set planner_backend=torch --eval-freq 1000 \
  --out $out/palpation_v2
bench --env $v1 --seeds 30 --algos rlap_mop --set planner_backend=torch --eval-freq 600 --critic-lr 2.5e-5 \
  --out $out/cartpole_critic_lr_2.5e-5
bench --env InvertedPendulum-v5 --seeds 30 --algos rlap_mop --hyperparams benchmarks/own_env/inverted_pendulum.yml \
  --eval-freq 2500 --eval-episodes 10 --out $out/inverted_pendulum
bench --env $v1 --seeds 10 --algos rlap_mop_td3 rlap_mop_sac --eval-freq 600 --out $out/cartpole_td3_sac
