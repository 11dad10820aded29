"""Policies of RLAP-MOP: RLAP's actor-critic with the multi-objective reward model."""

from sb3_rlap.common.policies import MlpPolicy, RLAPPolicy

__all__ = ["MlpPolicy", "RLAPPolicy"]
