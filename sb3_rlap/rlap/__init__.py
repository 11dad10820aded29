"""RLAP's machinery (decision module, reward model, planned pairs, MSD term, lambda schedule) and the
updates that carry it on DDPG/TD3 and SAC bases."""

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
