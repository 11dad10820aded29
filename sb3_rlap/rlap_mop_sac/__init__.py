from sb3_rlap.rlap_mop_sac.policies import MlpPolicy
from sb3_rlap.rlap_mop_sac.rlap_mop_sac import RLAP_MOP_SAC

__all__ = ["RLAP_MOP_SAC", "MlpPolicy"]
