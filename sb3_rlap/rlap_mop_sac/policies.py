"""Policies of RLAP_MOP_SAC: the base actor-critic with the multi-objective reward model."""

from sb3_rlap.common.policies import RLAPSACPolicy

MlpPolicy = RLAPSACPolicy

__all__ = ["MlpPolicy", "RLAPSACPolicy"]
