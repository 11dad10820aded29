"""What the critic's trust costs: one estimate (``CriticTrust.update``) against one gradient step of DDPG at the
same settings, in one process, amortised over ``critic_trust.freq`` environment steps.

    python benchmarks/critic_trust_cost.py [--steps 3000] [--repeats 50]

Prints the median time of either and the estimate's cost in gradient steps per environment step (the budget
is 0.05). The model is RLAP-MOP at the paper's cart-pole settings (the YAML of the benchmark), trained
``--steps`` steps first so that the buffer holds completed episodes. Each estimate reads the newest
``critic_trust.window`` transitions (2000, the default, and 10 000), set on the model after construction.
"""

# The committed critic_trust_cost_result.txt predates this surface (its windows were set by the trust_window
# argument, and each estimate also computed an R^2); commit 0ea2aa1 is the last whose code has that argument.

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th

from sb3_rlap import RLAP_MOP, DDPGBaseline


def median_seconds(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    th.set_num_threads(1)
    paper = dict(
        policy_kwargs=dict(net_arch=[50], optimizer_class=th.optim.RMSprop),
        learning_rate=1e-3,
        actor_learning_rate=2.5e-5,
        batch_size=64,
        learning_starts=200,
        tau=0.01,
        seed=0,
        device="cpu",
    )
    ddpg = DDPGBaseline("MlpPolicy", "sb3_rlap/MOCartPole-v1", buffer_size=6000, **paper)
    ddpg.learn(1000)
    gradient = median_seconds(lambda: ddpg.train(gradient_steps=1, batch_size=ddpg.batch_size), args.repeats)
    for window in (2000, 10_000):
        model = RLAP_MOP(
            "MlpPolicy",
            "sb3_rlap/MOCartPole-v1",
            buffer_size=max(6000, window),
            planner="torch",
            **paper,
        )
        model.critic_trust.window = window
        model.learn(args.steps if window == 2000 else window + 1000)
        estimate = median_seconds(model._estimate_critic_trust, args.repeats)
        per_step = estimate / gradient / model.critic_trust.freq
        print(
            f"critic_trust.window={window:6d}: estimate {1e3 * estimate:.2f} ms, "
            f"DDPG gradient step {1e3 * gradient:.2f} ms, {len(model.replay_buffer.observations)} rows; "
            f"cost {per_step:.4f} gradient steps per env step "
            f"(critic_trust.freq={model.critic_trust.freq}; budget 0.05)"
        )


if __name__ == "__main__":
    main()
