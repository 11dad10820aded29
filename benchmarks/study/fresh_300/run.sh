#!/usr/bin/env bash
# A candidate's confirmation (benchmarks/v1/study/CHOICE.md) on fresh seeds that no algorithm ran before: the
# baselines (DDPG or the base, and the paper's RLAP-MOP, as benchmarks/v1/run.sh runs them) in <out>/<task>/, the
# candidate (as benchmarks/v1/confirm/run.sh runs a mode) in <out>/<candidate>/<task>/; judged by
#   python benchmarks/v1/confirm/targets.py --fresh <out> --mode <candidate>
# Resumable: finished runs are kept. The candidates (CANDIDATE=, phase_n unless named):
#   phase_n: seeds 300-, out benchmarks/v1/fresh: `auto` on `rank`, 0.8 without the guards before the first
#            estimate on DDPG and TD3, 0.5 with them on SAC;
#   phase_r: seeds 400-, out benchmarks/v1/fresh_400: phase_n's with, on DDPG and TD3, the trust ended only below
#            0.5 (trust_exit_threshold). Its baselines ran first, under phase p's name (SIDES=base: no candidate
#            changes them), while phase p, which failed its tuning-seed rules, was not confirmed.
#   phase_t: phase_r's candidate and seeds, with the critic lr 2.5e-5 task on 100 seeds 500-599 in
#            benchmarks/v1/fresh_500 (DDPG on all, the paper's RLAP-MOP on the controls 500-509 and on every seed
#            where the candidate trusted its critic; on the others the candidate trains as the paper's).
#   bash benchmarks/v1/fresh/run.sh                  (or TASKS="palpation ..." for some tasks, TASKS= for none;
#   SIDES=base for the baselines alone, which no candidate changes; STALE=--accept-stale reuses finished runs of
#   older code that trains them bitwise the same, benchmarks/fingerprints.py)
set -euo pipefail
candidate=${CANDIDATE:-phase_n}
case $candidate in
  phase_n) first=300 out=${FRESH_OUT:-benchmarks/v1/fresh} ddpg_own="--set trust_unestimated=false"
    order="cartpole_critic_lr_2.5e-5 cartpole_sac palpation cartpole_paper cartpole_td3 palpation_v2 inverted_pendulum" ;;
  phase_r) first=400 out=${FRESH_OUT:-benchmarks/v1/fresh_400}
    ddpg_own="--set trust_unestimated=false --set trust_exit_threshold=0.5"
    order="cartpole_critic_lr_2.5e-5 cartpole_paper palpation cartpole_td3 cartpole_sac inverted_pendulum palpation_v2" ;;
  phase_t) first=400 out=${FRESH_OUT:-benchmarks/v1/fresh_400} candidate=phase_r
    ddpg_own="--set trust_unestimated=false --set trust_exit_threshold=0.5"
    base_alone="cartpole_paper cartpole_td3 cartpole_sac inverted_pendulum"
    order="critic_lr_500 cartpole_paper palpation cartpole_td3 cartpole_sac inverted_pendulum palpation_v2" ;;
  *) echo "no candidate $candidate (phase_n, phase_r, phase_t)" >&2; exit 2 ;;
esac
seeds() { seq -s ' ' $first $((first - 1 + $1)); }
bench() { python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-plan ${STALE:-} "$@"; }
paper="--set planning=paper"
auto="--set planning=auto --set trust_estimate=rank --audit-freq 1000"
ddpg_auto="$auto --set trust_threshold=0.8 $ddpg_own"
sac_auto="$auto --set trust_threshold=0.5 --set trust_unestimated=true"
torch_flag="--set planner_backend=torch"
v1=sb3_rlap/MOCartPole-v1
pendulum="--env InvertedPendulum-v5 --hyperparams benchmarks/own_env/inverted_pendulum.yml --eval-freq 2500 --eval-episodes 10"
# The base alone (no paper's RLAP-MOP, no RLAP settings) on the tasks in $base_alone, whose targets do not read the
# paper's row (targets.py: its kind is not "helps").
alone() {
  if [ $who = base ] && [[ " ${base_alone:-} " == *" $t "* ]]; then algos=${algos%% *} mode= torch=; fi
}
# One task at a time, baselines then candidate, the riskiest first, so that every finished task is a whole verdict.
task() {  # task NAME: both sides of one task (or those SIDES names: base, candidate)
  local t=$1 who mode algos dir torch
  if [ $t = critic_lr_500 ]; then critic_lr_500; return; fi
  for who in ${SIDES:-base candidate}; do
    torch=$torch_flag  # per side: `alone` drops it for the base alone
    if [ $who = base ]; then mode=$paper algos="ddpg rlap_mop" dir=$out; else mode=$ddpg_auto algos=rlap_mop dir=$out/$candidate; fi
    case $t in
      cartpole_critic_lr_2.5e-5) bench --env $v1 --seeds $(seeds 30) --algos $algos $torch $mode --eval-freq 600 \
        --critic-lr 2.5e-5 --out $dir/$t ;;
      cartpole_sac) if [ $who = base ]; then algos="sac rlap_mop_sac"; else algos=rlap_mop_sac mode=$sac_auto; fi; alone
        bench --env $v1 --seeds $(seeds 10) --algos $algos $mode --eval-freq 600 --out $dir/$t ;;
      cartpole_td3) if [ $who = base ]; then algos="td3 rlap_mop_td3"; else algos=rlap_mop_td3; fi; alone
        bench --env $v1 --seeds $(seeds 10) --algos $algos $mode --eval-freq 600 --out $dir/$t ;;
      cartpole_paper) alone; bench --env $v1 --seeds $(seeds 30) --algos $algos $torch $mode --eval-freq 600 --out $dir/$t ;;
      palpation) bench --env sb3_rlap/Palpation-v1 --seeds $(seeds 20) --algos $algos $torch $mode --eval-freq 1000 \
        --out $dir/$t ;;
      palpation_v2) bench --env sb3_rlap/Palpation-v2 --seeds $(seeds 20) --algos $algos $torch $mode --eval-freq 1000 \
        --out $dir/$t ;;
      inverted_pendulum) alone; bench $pendulum --seeds $(seeds 30) --algos $algos --audit-freq 1000 $mode --out $dir/$t ;;
      *) echo "no task $t" >&2; exit 2 ;;
    esac
  done
}
# Phase t's critic lr 2.5e-5 task: the paper's runs where the candidate's critic was trusted, read off its audit
# windows (an estimate at least the trust threshold) once its runs are done.
critic_lr_500() {
  local dir=${FRESH_500:-benchmarks/v1/fresh_500} t=cartpole_critic_lr_2.5e-5 trusted
  local critic="--env $v1 --eval-freq 600 --critic-lr 2.5e-5"
  if [[ ${SIDES:-base candidate} == *base* ]]; then
    bench $critic --seeds $(seq -s ' ' 500 599) --algos ddpg --out $dir/$t
    bench $critic --seeds $(seq -s ' ' 500 509) --algos rlap_mop $torch_flag $paper --out $dir/paper_controls/$t
  fi
  [[ ${SIDES:-base candidate} == *candidate* ]] || return 0
  bench $critic --seeds $(seq -s ' ' 500 599) --algos rlap_mop $torch_flag $ddpg_auto --out $dir/$candidate/$t
  trusted=$(python benchmarks/v1/confirm/targets.py --trusted-seeds $dir/$candidate/$t)
  if [ -n "$trusted" ]; then
    bench $critic --seeds $(printf '%s\n' $(seq 500 509) $trusted | sort -nu) --algos rlap_mop $torch_flag $paper --out $dir/paper_controls/$t
  fi
}
for t in ${TASKS-$order}; do
  task $t
done
# Other settings on the same seeds where a target failed, in <out>/<setting>/<task> (a diagnosis: what
# carries the failure; no choice is made from it):  TASKS= DIAGNOSE="guarded/cartpole_paper" bash ...
#   guarded: planning="guarded"; imitation_off: the paper's mode without the imitation term (msd_coef=0);
#   paper: the paper's mode, with the audit on
for d in ${DIAGNOSE-}; do
  case ${d%%/*} in
    guarded) setting="--set planning=guarded" ;;
    imitation_off) setting="--set planning=paper --set msd_coef=0" ;;
    paper) setting="--set planning=paper" ;;
    *) echo "no diagnosis setting ${d%%/*}" >&2; exit 2 ;;
  esac
  case ${d#*/} in
    cartpole_paper) bench --env $v1 --seeds $(seeds 30) --algos rlap_mop $torch_flag $setting --audit-freq 1000 \
      --eval-freq 600 --out $out/$d ;;
    *) echo "no diagnosis run defined for ${d#*/}" >&2; exit 2 ;;
  esac
done
