"""Policies of RLAP_SOP_TD3: the base actor-critic with the multi-objective reward model."""

from sb3_rlap.common.policies import RLAPPolicy

MlpPolicy = RLAPPolicy

__all__ = ["MlpPolicy", "RLAPPolicy"]
