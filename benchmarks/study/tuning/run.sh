#!/usr/bin/env bash
# The mechanism study of the planning modes on the tuning seeds 100-119 (never the report seeds 0-29):
# RLAP-MOP at the paper's settings on MOCartPole-v1, one change at a time, the planner audit on.
#   bash benchmarks/v1/study/run.sh [phase]      (resumable: finished runs are kept; STALE=--accept-stale reuses
#   those of older code that trains them bitwise the same, benchmarks/fingerprints.py)
set -euo pipefail
SEEDS="100 101 102 103 104 105 106 107 108 109"
v1=sb3_rlap/MOCartPole-v1
bench() {
  out=$1; shift
  python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-freq 600 --audit-freq 1000 ${STALE:-} --env $v1 \
    --seeds $SEEDS --out "${STUDY_OUT:-benchmarks/v1/study}/$out" "$@"
}
mop() { out=$1; shift; bench "$out" --algos rlap_mop --set planner_backend=torch "$@"; }
palp() { task=$1 out=$2; shift 2; bench "palpation_$task/$out" --env sb3_rlap/Palpation-$task --eval-freq 1000 "$@"; }
phase=${1:-a}
if [ "$phase" = a ]; then
  bench ddpg --algos ddpg
  mop paper
  mop imitation_q --set imitation_filter=q
  mop accept_q --set plan_acceptance=q
  mop accept_q_imitation_q --set plan_acceptance=q --set imitation_filter=q
  mop execute_off --set execute_plans=false
  mop imitation_off --set msd_coef=0
  mop trust_0.1 --set trust_region=0.1
  mop trust_0.3 --set trust_region=0.3
  mop trust_0.1_imitation_q --set trust_region=0.1 --set imitation_filter=q
fi
# The same at the paper's second setting, critic lr 2.5e-5, for the candidates of phase a.
if [ "$phase" = b ]; then
  bench ddpg_clr --algos ddpg --critic-lr 2.5e-5
  mop paper_clr --critic-lr 2.5e-5
  mop accept_q_imitation_q_clr --critic-lr 2.5e-5 --set plan_acceptance=q --set imitation_filter=q
  mop accept_q_clr --critic-lr 2.5e-5 --set plan_acceptance=q
fi
if [ "$phase" = c ]; then
  mop warm_start --set warm_start=true
  mop target_none --set reward_transform=none
  mop target_sigmoid --set reward_transform=sigmoid
  mop selection_knee --set selection=knee
fi
# The audit's pointer (plans no better than pi(s), imitated with a growing lambda): imitation off, checked at
# critic lr 2.5e-5 and on both palpation tasks on the same tuning seeds (phase b's DDPG and paper rows there;
# the guarded RLAP-MOP on palpation is the report seeds' table, benchmarks/v1/confirm).
if [ "$phase" = d ]; then
  mop imitation_off_clr --critic-lr 2.5e-5 --set msd_coef=0
  for task in v1 v2; do
    palp $task ddpg --algos ddpg
    palp $task paper --algos rlap_mop --set planner_backend=torch
    palp $task imitation_off --algos rlap_mop --set planner_backend=torch --set msd_coef=0
  done
fi
# The audit's evidence as the judge where the critic is not one: imitation gated by the audit (--audit-gate,
# PlannerAuditCallback(gate_imitation=True)), at both settings and on both palpation tasks.
if [ "$phase" = e ]; then
  mop audit_gate --audit-gate
  palp v1 audit_gate --algos rlap_mop --set planner_backend=torch --audit-gate
  mop audit_gate_clr --critic-lr 2.5e-5 --audit-gate
  palp v2 audit_gate --algos rlap_mop --set planner_backend=torch --audit-gate
fi
# Palpation-v2 with 10 more tuning seeds (110-119) for the audit gate's rule (CHOICE.md): at 10 even the paper's
# help there is not significant.
if [ "$phase" = f ]; then
  more="--seeds $SEEDS 110 111 112 113 114 115 116 117 118 119"
  palp v2 ddpg --algos ddpg $more
  palp v2 paper --algos rlap_mop --set planner_backend=torch $more
  palp v2 audit_gate --algos rlap_mop --set planner_backend=torch --audit-gate $more
fi
# One default for every regime (CHOICE.md): the beside rows extended to the tuning seeds 110-119 (in more/, beside
# the committed 100-109), the guarded rows of palpation on 110-119 (phase g2: 100-109), the critic's trust
# estimates logged beside the audit (phase g); then planning=auto on 100-119 (phase h).
more="--seeds 110 111 112 113 114 115 116 117 118 119"
all="--seeds $SEEDS 110 111 112 113 114 115 116 117 118 119"
guarded="--set plan_acceptance=q --set imitation_filter=q"
if [ "$phase" = g ]; then
  bench more/ddpg --algos ddpg $more
  mop more/paper $more
  mop more/accept_q_imitation_q $guarded $more
  bench more/ddpg_clr --algos ddpg --critic-lr 2.5e-5 $more
  mop more/paper_clr --critic-lr 2.5e-5 $more
  mop more/accept_q_imitation_q_clr --critic-lr 2.5e-5 $guarded $more
  palp v1 more/ddpg --algos ddpg $more
  palp v1 more/paper --algos rlap_mop --set planner_backend=torch $more
  for task in v1 v2; do palp $task guarded --algos rlap_mop --set planner_backend=torch $guarded $more; done
fi
# The guarded rows of palpation on the rest of the tuning seeds (the same folders, resumed).
if [ "$phase" = g2 ]; then
  for task in v1 v2; do palp $task guarded --algos rlap_mop --set planner_backend=torch $guarded $all; done
fi
if [ "$phase" = h ]; then
  mop auto --set planning=auto $all
  mop auto_clr --critic-lr 2.5e-5 --set planning=auto $all
  for task in v1 v2; do palp $task auto --algos rlap_mop --set planner_backend=torch --set planning=auto $all; done
fi
# planning=auto on the rank estimate at 0.8 (CHOICE.md, phase i; its threshold read off phase g's windows).
rank="--set planning=auto --set trust_estimate=rank --set trust_threshold=0.8"
if [ "$phase" = i ]; then
  mop auto_rank $rank $all
  mop auto_rank_clr --critic-lr 2.5e-5 $rank $all
  for task in v1 v2; do palp $task auto_rank --algos rlap_mop --set planner_backend=torch $rank $all; done
fi
# SAC (then TD3) on the tuning seeds 100-109: the base, auto on rank at 0.8, the paper's and the guarded mode, the rows a
# next candidate for the default is judged on (auto missed SAC's report-seed target, docs/results.md); no choice here.
if [ "$phase" = j ]; then
  for base in sac td3; do
    bench $base --algos $base
    bench ${base}_auto_rank --algos rlap_mop_$base $rank
    bench ${base}_paper --algos rlap_mop_$base --set planning=paper
    bench ${base}_guarded --algos rlap_mop_$base --set planning=guarded
  done
fi
# auto on the rank estimate with SAC's own threshold, 0.5 (CHOICE.md, phase k; read off phase j's windows): the
# candidate on the tuning seeds 100-119, SAC and its paper and guarded rows extended to 110-119 (in more/).
if [ "$phase" = k ]; then
  bench more/sac --algos sac $more
  bench sac_auto_rank_0.5 --algos rlap_mop_sac --set planning=auto --set trust_estimate=rank --set trust_threshold=0.5 $all
  bench more/sac_paper --algos rlap_mop_sac --set planning=paper $more
  bench more/sac_guarded --algos rlap_mop_sac --set planning=guarded $more
fi
# auto on the rank estimate at 0.8 with the guards in force until the first estimate (CHOICE.md, phase l): every task
# of the study on the tuning seeds, SAC first (100-119; TD3 100-109), the beside rows those of phases g-k.
start="$rank --set trust_unestimated=true"
if [ "$phase" = l ]; then
  bench sac_auto_start_guarded --algos rlap_mop_sac $start $all
  mop auto_start_guarded_clr --critic-lr 2.5e-5 $start $all
  palp v2 auto_start_guarded --algos rlap_mop --set planner_backend=torch $start $all
  palp v1 auto_start_guarded --algos rlap_mop --set planner_backend=torch $start $all
  mop auto_start_guarded $start $all
  bench td3_auto_start_guarded --algos rlap_mop_td3 $start
fi
# Phase l's candidate with SAC's threshold 0.5 (CHOICE.md, phase m): its SAC row on the tuning seeds 100-119; its
# DDPG and TD3 rows are phase l's (the SAC threshold leaves them bitwise as they are), resumed after it.
if [ "$phase" = m ]; then
  bench sac_auto_start_guarded_0.5 --algos rlap_mop_sac --set planning=auto --set trust_estimate=rank \
    --set trust_threshold=0.5 --set trust_unestimated=true $all
  bash "$0" l
fi
# Phase n's auto (rank: 0.8 on DDPG and TD3, 0.5 with the guards before the first estimate on SAC) with no imitation
# while the critic is trusted (imitation_filter=all; CHOICE.md, phase o), the riskiest task first. On Palpation-v2 only
# the seed whose phase i run trusted its critic (118) and a control (103): the others train as phase i's, bitwise.
off="--set imitation_filter=all"
if [ "$phase" = o ]; then
  mop auto_imitation_off $rank $off $all
  bench sac_auto_imitation_off --algos rlap_mop_sac --set planning=auto --set trust_estimate=rank \
    --set trust_threshold=0.5 --set trust_unestimated=true $off $all
  bench td3_auto_imitation_off --algos rlap_mop_td3 $rank $off
  mop auto_imitation_off_clr --critic-lr 2.5e-5 $rank $off $all
  palp v1 auto_imitation_off --algos rlap_mop --set planner_backend=torch $rank $off $all
  palp v2 auto_imitation_off --algos rlap_mop --set planner_backend=torch $rank $off --seeds 103 118
fi
# Plans always executed, imitated only while an estimate says the critic is not trusted (CHOICE.md, phase p), on
# DDPG and TD3 (SAC's candidate is phase m's); every seed, the riskiest task first.
untrusted="$rank --set trust_unestimated=true --set plan_acceptance=always --set imitation_filter=all"
if [ "$phase" = p ]; then
  mop auto_imitate_untrusted_clr --critic-lr 2.5e-5 $untrusted $all
  mop auto_imitate_untrusted $untrusted $all
  palp v1 auto_imitate_untrusted --algos rlap_mop --set planner_backend=torch $untrusted $all
  bench td3_auto_imitate_untrusted --algos rlap_mop_td3 $untrusted
  palp v2 auto_imitate_untrusted --algos rlap_mop --set planner_backend=torch $untrusted $all
fi
# Phase p's candidate with the cart-pole rules on 40 tuning seeds (CHOICE.md, phase q): seeds 120-139 added to the
# beside rows (in more2/) and to the candidate's folders, then phase p's other tasks.
if [ "$phase" = q ]; then
  forty="--seeds $(seq -s ' ' 100 139)" more2="--seeds $(seq -s ' ' 120 139)"
  bench more2/ddpg_clr --algos ddpg --critic-lr 2.5e-5 $more2
  mop more2/paper_clr --critic-lr 2.5e-5 $more2
  mop auto_imitate_untrusted_clr --critic-lr 2.5e-5 $untrusted $forty
  bench more2/ddpg --algos ddpg $more2
  mop auto_imitate_untrusted $untrusted $forty
  palp v1 auto_imitate_untrusted --algos rlap_mop --set planner_backend=torch $untrusted $all
  bench td3_auto_imitate_untrusted --algos rlap_mop_td3 $untrusted
  palp v2 auto_imitate_untrusted --algos rlap_mop --set planner_backend=torch $untrusted $all
fi
# Phase i's auto with the trust ended only below 0.5 (trust_exit_threshold; CHOICE.md, phase r) on DDPG and TD3 (SAC's
# candidate is phase m's): the cart-pole on 40 tuning seeds, the riskiest first; on Palpation-v2 the seed whose phase
# i run trusted its critic (118) and a control (103): the others train as phase i's, bitwise.
exiting="$rank --set trust_exit_threshold=0.5"
if [ "$phase" = r ]; then
  forty="--seeds $(seq -s ' ' 100 139)"
  mop auto_rank_exit $exiting $forty
  mop auto_rank_exit_clr --critic-lr 2.5e-5 $exiting $forty
  palp v1 auto_rank_exit --algos rlap_mop --set planner_backend=torch $exiting $all
  bench td3_auto_rank_exit --algos rlap_mop_td3 $exiting
  palp v2 auto_rank_exit --algos rlap_mop --set planner_backend=torch $exiting --seeds 103 118
fi
# Phase r's candidate with the cart-pole rules on 80 tuning seeds (CHOICE.md, phase s): seeds 140-179 added to the
# beside rows (in more3/) and to the candidate's folders, the critic lr 2.5e-5 first, then phase r's other tasks.
if [ "$phase" = s ]; then
  eighty="--seeds $(seq -s ' ' 100 179)" more3="--seeds $(seq -s ' ' 140 179)"
  bench more3/ddpg_clr --algos ddpg --critic-lr 2.5e-5 $more3
  mop more3/paper_clr --critic-lr 2.5e-5 $more3
  mop auto_rank_exit_clr --critic-lr 2.5e-5 $exiting $eighty
  bench more3/ddpg --algos ddpg $more3
  mop auto_rank_exit $exiting $eighty
  palp v1 auto_rank_exit --algos rlap_mop --set planner_backend=torch $exiting $all
  bench td3_auto_rank_exit --algos rlap_mop_td3 $exiting
  palp v2 auto_rank_exit --algos rlap_mop --set planner_backend=torch $exiting --seeds 103 118
fi
# warm_generations=5 (a planned env's search resumed for 5 generations) against the fresh search of the paper rows,
# on the tuning seeds 100-109 (python benchmarks/v1/study/warm_rule.py).
# planning=paper named: the paper rows ran it as the default.
if [ "$phase" = w ]; then
  warm="--set planning=paper --set warm_generations=5"
  mop warm_generations_5 $warm
  mop warm_generations_5_clr --critic-lr 2.5e-5 $warm
  palp v2 warm_generations_5 --algos rlap_mop --set planner_backend=torch $warm
fi
