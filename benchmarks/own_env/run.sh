#!/usr/bin/env bash
# RLAP-MOP vs the DDPG baseline on two envs from outside the paper (docs/own_env.md), 10 seeds each:
#   bash benchmarks/own_env/run.sh
set -euo pipefail
here=benchmarks/own_env
python -m sb3_rlap.experiments.benchmark --set planning=paper --env mo-mountaincarcontinuous-v0 --algos ddpg rlap_mop --seeds 10 \
  --hyperparams $here/mountaincar.yml --eval-freq 2500 --eval-episodes 10 --jobs "${JOBS:-1}" --out $here/mountaincar
python -m sb3_rlap.experiments.benchmark --set planning=paper --env InvertedPendulum-v5 --algos ddpg rlap_mop --seeds 10 \
  --hyperparams $here/inverted_pendulum.yml --eval-freq 2500 --eval-episodes 10 --jobs "${JOBS:-1}" \
  --out $here/inverted_pendulum
