#!/usr/bin/env bash
# Issue 20's comparison on the calibrated Palpation-v2 (the paper's success, danger on F, dn and dalpha;
# docs/palpation.md, docs/calibration.md), in the order it was run:
#   bash benchmarks/v2/run.sh
# The paper's algorithm (planning=paper), torch planner as on v1; every run is also evaluated with planning at
# inference, and the table has both success rates (SR: the band reached; SR held: in it on the last step).
set -euo pipefail
out=${V2_OUT:-benchmarks/v2}
v2=sb3_rlap/Palpation-v2
python -m sb3_rlap.experiments.benchmark --jobs "${JOBS:-2}" --eval-plan --eval-freq 1000 --set planning=paper \
  --env $v2 --seeds 20 --algos ddpg rlap_sop rlap_mop --set planner=torch --out $out/palpation
# Fig. 5 on v2: 15, 20 and 25 mm targets, with and without planning, 10 episodes each.
python examples/palpation_extendibility.py --env $v2 --planner torch --out $out/palpation_extendibility
# Where the training episodes fail, and whether the planner acted in the 5 steps before each failure.
python benchmarks/palpation_diagnosis.py --env $v2 --seeds 3 --out $out/palpation_diagnosis.json \
  > $out/palpation_diagnosis_result.txt
