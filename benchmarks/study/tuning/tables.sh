#!/usr/bin/env bash
# The planning study's tables (docs/results.md) from the folders benchmarks/v1/study/run.sh writes:
#   bash benchmarks/v1/study/tables.sh
set -euo pipefail
cd "$(dirname "$0")"
rows() { python summarize.py --rows "$@"; }
v1=(execute_off imitation_off trust_0.1 trust_0.3 trust_0.1_imitation_q warm_start target_none target_sigmoid selection_knee)
rows ddpg=ddpg paper=paper imitation_q=imitation_q accept_q=accept_q accept_q_imitation_q=accept_q_imitation_q \
  $(for v in "${v1[@]}" audit_gate; do printf '%s=%s ' "$v" "$v"; done) > table_paper_lrs.md
rows ddpg=ddpg_clr paper=paper_clr accept_q=accept_q_clr accept_q_imitation_q=accept_q_imitation_q_clr \
  imitation_off=imitation_off_clr audit_gate=audit_gate_clr > table_critic_lr_2.5e-5.md
for task in v1 v2; do
  rows ddpg=palpation_$task/ddpg paper=palpation_$task/paper imitation_off=palpation_$task/imitation_off \
    audit_gate=palpation_$task/audit_gate > table_palpation_$task.md
done
