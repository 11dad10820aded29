#!/usr/bin/env bash
# Issue 19's confirmation, on the report seeds, of the default chosen on the tuning seeds
# (benchmarks/v1/study) and committed before these ran. Only the new default runs here; DDPG, the paper's
# RLAP-MOP and the other baselines are the committed runs of benchmarks/v1/* (same seeds, settings, code
# paths: the paper's algorithm is bitwise unchanged, benchmarks/fingerprints.py), compared by
# benchmarks/v1/study/summarize.py --rows (docs/results.md). Resumable: finished runs are kept. The critic-lr setting runs last
# (CLR_SEEDS=10 runs its first 10 seeds, PALP_SEEDS=10 palpation's; a rerun with 30 and 20 adds the rest).
#   bash benchmarks/v1/confirm/run.sh [guarded|auto_rank|auto_rank_sac_0.5]    (auto_rank: planning="auto" on the
#   rank estimate at 0.8, the candidate of the study's phase i, in benchmarks/v1/confirm/auto_rank/;
#   auto_rank_sac_0.5: the same with SAC's threshold 0.5, phase k's candidate, which trains DDPG and TD3 bitwise as
#   auto_rank does: only its SAC runs, in benchmarks/v1/confirm/auto_rank_sac_0.5/; auto_start_guarded: auto_rank
#   with the guards in force until the first estimate and SAC's threshold 0.5, phase m's candidate, every task,
#   TD3 and SAC in two folders)
set -euo pipefail
case ${1:-guarded} in
  guarded) mode="--set planning=guarded" out=${CONFIRM_OUT:-benchmarks/v1/confirm} ;;
  auto_rank) mode="--set planning=auto --set trust_estimate=rank --set trust_threshold=0.8"
    out=${CONFIRM_OUT:-benchmarks/v1/confirm/auto_rank} ;;
  auto_rank_sac_0.5) mode="--set planning=auto --set trust_estimate=rank --set trust_threshold=0.5"
    out=${CONFIRM_OUT:-benchmarks/v1/confirm/auto_rank_sac_0.5} ;;
  auto_start_guarded)
    mode="--set planning=auto --set trust_estimate=rank --set trust_threshold=0.8 --set trust_unestimated=true"
    sac_mode="--set planning=auto --set trust_estimate=rank --set trust_threshold=0.5 --set trust_unestimated=true"
    out=${CONFIRM_OUT:-benchmarks/v1/confirm/auto_start_guarded} ;;
  *) echo "unknown mode ${1}: guarded, auto_rank, auto_rank_sac_0.5 or auto_start_guarded" >&2; exit 2 ;;
esac
sac_mode=${sac_mode:-$mode}
# STALE=--accept-stale reuses the runs finished before later commits that keep `guarded` bitwise (fingerprints).
bench() { python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-plan --audit-freq 1000 ${STALE:-} "$@"; }
v1=sb3_rlap/MOCartPole-v1
if [ "${1:-}" = auto_rank_sac_0.5 ]; then
  bench --env $v1 --seeds 10 --algos rlap_mop_sac $mode --eval-freq 600 --out $out/cartpole_td3_sac
  exit
fi
bench --env $v1 --seeds 30 --algos rlap_mop --set planner_backend=torch $mode --eval-freq 600 \
  --out $out/cartpole_paper
bench --env sb3_rlap/Palpation-v1 --seeds "${PALP_SEEDS:-20}" --algos rlap_mop --set planner_backend=torch $mode \
  --eval-freq 1000 \
  --out $out/palpation
# Palpation-v2 (issue 20's calibrated task; DDPG and the paper's RLAP-MOP are benchmarks/v2/palpation).
bench --env sb3_rlap/Palpation-v2 --seeds 20 --algos rlap_mop --set planner_backend=torch $mode \
  --eval-freq 1000 --out $out/palpation_v2
if [ "$sac_mode" = "$mode" ]; then
  bench --env $v1 --seeds 10 --algos rlap_mop_td3 rlap_mop_sac $mode --eval-freq 600 --out $out/cartpole_td3_sac
else  # SAC's own arguments: one folder per base
  bench --env $v1 --seeds 10 --algos rlap_mop_td3 $mode --eval-freq 600 --out $out/cartpole_td3
  bench --env $v1 --seeds 10 --algos rlap_mop_sac $sac_mode --eval-freq 600 --out $out/cartpole_sac
fi
# InvertedPendulum-v5 with the wrapper (DDPG and the paper's RLAP-MOP: benchmarks/v1/inverted_pendulum).
bench --env InvertedPendulum-v5 --seeds 30 --algos rlap_mop --hyperparams benchmarks/own_env/inverted_pendulum.yml \
  $mode --eval-freq 2500 --eval-episodes 10 --out $out/inverted_pendulum
bench --env $v1 --seeds "${CLR_SEEDS:-30}" --algos rlap_mop --set planner_backend=torch $mode \
  --eval-freq 600 \
  --critic-lr 2.5e-5 \
  --out $out/cartpole_critic_lr_2.5e-5
