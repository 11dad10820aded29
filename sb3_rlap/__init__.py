"""Reinforcement learning with additional planning (RLAP-SOP, RLAP-MOP) for Stable-Baselines3."""

import os
from typing import TYPE_CHECKING

from sb3_rlap.envs import register_envs

register_envs()

from sb3_rlap.common.training_failures import TrainingFailuresCallback
from sb3_rlap.registry import exported_variants
from sb3_rlap.rlap.planner_audit import PlannerAuditCallback

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time the algorithms are the registry's exported entries
    from sb3_rlap.ddpg_baseline import DDPGBaseline as DDPGBaseline
    from sb3_rlap.rlap_mop import RLAP_MOP as RLAP_MOP
    from sb3_rlap.rlap_mop_sac import RLAP_MOP_SAC as RLAP_MOP_SAC
    from sb3_rlap.rlap_mop_td3 import RLAP_MOP_TD3 as RLAP_MOP_TD3
    from sb3_rlap.rlap_sop import RLAP_SOP as RLAP_SOP
    from sb3_rlap.rlap_sop_td3 import RLAP_SOP_TD3 as RLAP_SOP_TD3

globals().update({name: entry.cls for name, entry in exported_variants().items()})

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as file_handler:
    __version__ = file_handler.read().strip()

__all__ = [*sorted(exported_variants()), "PlannerAuditCallback", "TrainingFailuresCallback", "__version__"]
