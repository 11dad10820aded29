"""Reinforcement learning with additional planning (RLAP-SOP, RLAP-MOP) for Stable-Baselines3."""

import os

from sb3_rlap.envs import register_envs

register_envs()

from sb3_rlap.common.training_failures import TrainingFailuresCallback
from sb3_rlap.ddpg_baseline import DDPGBaseline
from sb3_rlap.rlap.planner_audit import PlannerAuditCallback
from sb3_rlap.rlap_mop import RLAP_MOP
from sb3_rlap.rlap_mop_sac import RLAP_MOP_SAC
from sb3_rlap.rlap_mop_td3 import RLAP_MOP_TD3
from sb3_rlap.rlap_sop import RLAP_SOP
from sb3_rlap.rlap_sop_td3 import RLAP_SOP_TD3

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as file_handler:
    __version__ = file_handler.read().strip()

__all__ = [
    "RLAP_MOP",
    "RLAP_MOP_SAC",
    "RLAP_MOP_TD3",
    "RLAP_SOP",
    "RLAP_SOP_TD3",
    "DDPGBaseline",
    "PlannerAuditCallback",
    "TrainingFailuresCallback",
    "__version__",
]
