from sb3_rlap.ddpg_baseline.ddpg_baseline import DDPGBaseline

__all__ = ["DDPGBaseline"]
