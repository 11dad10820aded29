from sb3_rlap.rlap_mop_td3.policies import MlpPolicy
from sb3_rlap.rlap_mop_td3.rlap_mop_td3 import RLAP_MOP_TD3

__all__ = ["RLAP_MOP_TD3", "MlpPolicy"]
