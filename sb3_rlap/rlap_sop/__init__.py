from sb3_rlap.rlap_sop.policies import MlpPolicy
from sb3_rlap.rlap_sop.rlap_sop import RLAP_SOP

__all__ = ["RLAP_SOP", "MlpPolicy"]
