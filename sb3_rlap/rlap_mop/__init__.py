from sb3_rlap.rlap_mop.policies import MlpPolicy
from sb3_rlap.rlap_mop.rlap_mop import RLAP_MOP

__all__ = ["RLAP_MOP", "MlpPolicy"]
