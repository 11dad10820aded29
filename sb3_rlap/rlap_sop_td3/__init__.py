from sb3_rlap.rlap_sop_td3.policies import MlpPolicy
from sb3_rlap.rlap_sop_td3.rlap_sop_td3 import RLAP_SOP_TD3

__all__ = ["RLAP_SOP_TD3", "MlpPolicy"]
