"""RLAP's machinery (the component :class:`RLAP` with its decision module, reward learner and imitation term),
the planner sides (SOP, MOP) and the base sides (the DDPG/TD3 and SAC updates) an RLAP class is built from."""

from sb3_rlap.rlap.losses import NonFiniteLossError
from sb3_rlap.rlap.planning import MultiObjectivePlanning, SingleObjectivePlanning
from sb3_rlap.rlap.rlap import RLAP
from sb3_rlap.rlap.sac_updates import SACUpdates
from sb3_rlap.rlap.td3_updates import TD3Updates

__all__ = [
    "RLAP",
    "MultiObjectivePlanning",
    "NonFiniteLossError",
    "SACUpdates",
    "SingleObjectivePlanning",
    "TD3Updates",
]
