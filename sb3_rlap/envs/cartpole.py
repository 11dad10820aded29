"""Multi-objective cart-pole with a continuous force (Pan et al. 2019, section 4.1).

Physics: a cart of mass ``M`` on a rail carries a pendulum of mass ``m`` whose centroid is ``l``
from the pivot and whose inertia about the centroid is ``J = m l^2 / 3`` (a uniform rod of length
``2 l``). With ``theta`` the pole angle from upright (positive leaning towards ``+x``) and ``F`` the
force on the cart, the Lagrangian equations of motion are::

    (M + m) x'' + m l cos(theta) theta'' - m l sin(theta) theta'^2 = F - F0 x'
    (J + m l^2) theta'' + m l cos(theta) x'' - m g l sin(theta)     = -F1 theta'

They are solved for ``(x'', theta'')`` and integrated with classical Runge-Kutta (RK4) at a fixed
control period ``dt``, the force held constant over the period.

Constants from the paper (its reference [32]): ``m = 2.2 kg``, ``M = 1.3282 kg``, ``l = 0.304 m``,
``F0 = 22.915 N/(m/s)`` (cart viscous friction), ``F1 = 0.007056 N m/(rad/s)`` (pivot friction),
``g = 9.81 m/s^2``.

Constants the paper does not give, chosen here so that a simple controller
balances the pole and DDPG does not find it trivial:

- ``dt = 0.02 s`` (50 Hz control), RK4;
- ``bound_theta = 0.3 rad`` and ``bound_x = 0.8 m``: crossing either ends the episode (failure);
- ``force = 30 N * action`` with ``action`` in ``[-1, 1]``: with 15 N the pole cannot be caught
  from the bounds, with 30 N a saturated LQR balances from every start;
- initial state uniform in ``+-0.05`` for each of ``(theta, theta', x, x')``;
- 200 steps: reaching them is success (``info["is_success"] = True``) and truncates the episode.

State (observation) ``(theta, theta', x, x')``; action: the normalised force, shape ``(1,)``.
Rewards, both in ``[0, 1]`` and computed on the state after the step:

- ``r_p = exp(-10 |theta / bound_theta|)`` (primary: keep the pole upright);
- ``r_c = exp(-10 |x / bound_x|)`` (keep the cart centred).

The largest discounted return (``gamma = 0.99``, 200 steps, both rewards 1) is about 173.2.

This class is the MO-Gymnasium form (vector reward, ``reward_space``); ``sb3_rlap/MOCartPole-v0``
wraps it in MO-Gymnasium's ``LinearReward`` (scalar ``r_p + r_c``, vector in
``info["vector_reward"]``) so that Stable-Baselines3 trains on it directly.

The constants above are v0's, kept for continuity with its committed results. ``MOCartPole-v1``
(:class:`MOCartPoleV1Env`, the same class with other defaults) bounds all four states, the velocities for
RLAP's dangerous region only, and re-chooses the force limit, control period and initial spread so that the
paper's DDPG baseline reaches the paper's DDPG level (``docs/calibration.md``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class MOCartPoleEnv(gym.Env):
    """Cart-pole with a continuous force and two objectives (pole angle, cart position).

    :param bound_theta: pole-angle bound in radians; ``|theta| > bound_theta`` ends the episode
    :param bound_x: cart-position bound in metres; ``|x| > bound_x`` ends the episode
    :param max_force: force in newtons applied for ``action = 1``
    :param dt: control period in seconds (one RK4 step)
    :param max_steps: episode length counted as success
    :param init_noise: half-width of the uniform initial-state distribution (every variable)
    :param render_mode: ``None`` or ``"rgb_array"``
    :param bound_theta_dot: pole angular-velocity bound in rad/s, ``None`` for unbounded (v0); it enters
        ``state_bounds`` (RLAP's dangerous region) only and never ends the episode
    :param bound_x_dot: cart-velocity bound in m/s, ``None`` for unbounded (v0); danger only, like
        ``bound_theta_dot``
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012

    # Physical constants of the paper's cart-pole.
    gravity = 9.81
    pole_mass = 2.2
    cart_mass = 1.3282
    pole_half_length = 0.304
    cart_friction = 22.915
    pole_friction = 0.007056

    def __init__(
        self,
        bound_theta: float = 0.3,
        bound_x: float = 0.8,
        max_force: float = 30.0,
        dt: float = 0.02,
        max_steps: int = 200,
        init_noise: float = 0.05,
        render_mode: str | None = None,
        bound_theta_dot: float | None = None,
        bound_x_dot: float | None = None,
    ) -> None:
        super().__init__()
        if bound_theta <= 0 or bound_x <= 0 or max_force <= 0 or dt <= 0 or max_steps < 1:
            raise ValueError("bound_theta, bound_x, max_force and dt must be > 0 and max_steps >= 1")
        if any(bound is not None and not bound > 0 for bound in (bound_theta_dot, bound_x_dot)):
            raise ValueError("bound_theta_dot and bound_x_dot must be None (unbounded) or > 0")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.bound_theta = float(bound_theta)
        self.bound_x = float(bound_x)
        self.max_force = float(max_force)
        self.dt = float(dt)
        self.max_steps = int(max_steps)
        self.init_noise = float(init_noise)
        self.render_mode = render_mode
        self.bound_theta_dot = np.inf if bound_theta_dot is None else float(bound_theta_dot)
        self.bound_x_dot = np.inf if bound_x_dot is None else float(bound_x_dot)
        self.pole_inertia = self.pole_mass * self.pole_half_length**2 / 3.0

        # Generous finite limits: an episode ends long before the state could reach them.
        high = np.array([np.pi, 50.0, 2.0 * self.bound_x + 1.0, 20.0], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.reward_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.reward_dim = 2
        # RLAP plans near these bounds. Crossing theta's or x's ends the episode; the velocity bounds
        # (infinite in v0) only widen the dangerous region.
        high_bounds = np.array([self.bound_theta, self.bound_theta_dot, self.bound_x, self.bound_x_dot])
        self.state_bounds = np.array([-high_bounds, high_bounds])
        self.state = np.zeros(4)
        self.steps = 0

    def _derivatives(self, state: np.ndarray, force: float) -> np.ndarray:
        theta, theta_dot, _, x_dot = state
        m, ml = self.pole_mass, self.pole_mass * self.pole_half_length
        sin, cos = np.sin(theta), np.cos(theta)
        a11, a12 = self.cart_mass + m, ml * cos
        a22 = self.pole_inertia + ml * self.pole_half_length
        b1 = force - self.cart_friction * x_dot + ml * sin * theta_dot**2
        b2 = ml * self.gravity * sin - self.pole_friction * theta_dot
        det = a11 * a22 - a12 * a12
        x_acc = (b1 * a22 - a12 * b2) / det
        theta_acc = (a11 * b2 - a12 * b1) / det
        return np.array([theta_dot, theta_acc, x_dot, x_acc])

    def _rewards(self) -> np.ndarray:
        theta, _, x, _ = self.state
        return np.exp(-10.0 * np.abs([theta / self.bound_theta, x / self.bound_x])).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.state = self.np_random.uniform(-self.init_noise, self.init_noise, size=4)
        self.steps = 0
        return self.state.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool, dict]:
        force = self.max_force * float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        s, h = self.state, self.dt
        k1 = self._derivatives(s, force)
        k2 = self._derivatives(s + 0.5 * h * k1, force)
        k3 = self._derivatives(s + 0.5 * h * k2, force)
        k4 = self._derivatives(s + h * k3, force)
        self.state = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.steps += 1

        theta, _, x, _ = self.state
        terminated = bool(abs(theta) > self.bound_theta or abs(x) > self.bound_x)
        truncated = not terminated and self.steps >= self.max_steps
        info: dict[str, Any] = {"force": force}
        if terminated or truncated:
            info["is_success"] = truncated
        return self.state.astype(np.float32), self._rewards(), terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        return _draw_cartpole(self.state, self.bound_x, self.pole_half_length)


class MOCartPoleV1Env(MOCartPoleEnv):
    """MOCartPole-v1: v0's physics, rewards and termination; bounds on all four states; recalibrated constants.

    Registered as ``sb3_rlap/mo-cartpole-v1`` (this class) and ``sb3_rlap/MOCartPole-v1`` (scalarised). Only
    constructor defaults differ from :class:`MOCartPoleEnv` (v0); every argument can still be overridden.
    The constants the paper does not give were re-chosen (``docs/calibration.md``,
    search script ``benchmarks/calibration/calibrate_cartpole.py``):

    - ``max_force = 80 N`` (v0: 30 N), ``dt = 0.01 s`` (100 Hz, RK4; v0: 0.02 s) and ``init_noise = 0.02``
      (initial state uniform in +-0.02 rad, rad/s, m, m/s; v0: 0.05). Calibrated with DDPG runs only, never
      RLAP's: the paper's DDPG baseline (the ``sb3_rlap/MOCartPole-v0`` entry of ``hyperparams/ddpg.yml``,
      6000 steps) reaches SR ~0 on v0 where the paper reports 0.98. The force limit is the main lever
      but not enough alone (70 and 80 N: SR 0.64 and 0.66 over 10 seeds); with the faster control period
      and the smaller initial spread added, DDPG reaches SR 0.92 (std 0.17), ER 117 (std 14) over 10 seeds
      (paper: SR 0.98, ER 91.6; ``docs/calibration.md`` has the search and the numbers). 80 N is about 2.3
      times the weight of cart and pole together (3.53 kg) and against the cart's viscous friction of
      22.9 N/(m/s) holds the cart at about 3.5 m/s: a strong but plausible motor-driven lab cart; 100 Hz
      is an ordinary control rate. An episode of 200 steps now lasts 2 s.
    - ``bound_theta_dot = 2.5 rad/s`` and ``bound_x_dot = 1.1 m/s``: danger-only bounds. They enter
      ``state_bounds`` (so RLAP plans beyond 80 % of them, as the paper bounds every state), never the
      termination, which stays ``|theta| > bound_theta`` or ``|x| > bound_x``. Chosen by recoverability,
      not by any learning result: on a grid (0.25 rad/s and 0.1 m/s steps), the largest bound B such that
      a saturated LQR (force limited to 80 N) still balances for a full 200-step episode at least 80 % of 400
      states with that velocity at +-0.8 B, theta and x uniform in 80 % of their bounds and the other
      velocity in +-0.02 (2.5 rad/s: 87 % saved, 2.75: 79 %; 1.1 m/s: 84 %, 1.2: 76 %).
    - Unchanged from v0: ``bound_theta = 0.3 rad``, ``bound_x = 0.8 m`` (termination), ``max_steps = 200``
      (success), the rewards, and the paper's masses, length and frictions.
    """

    def __init__(
        self,
        bound_theta: float = 0.3,
        bound_x: float = 0.8,
        max_force: float = 80.0,
        dt: float = 0.01,
        max_steps: int = 200,
        init_noise: float = 0.02,
        render_mode: str | None = None,
        bound_theta_dot: float | None = 2.5,
        bound_x_dot: float | None = 1.1,
    ) -> None:
        super().__init__(
            bound_theta=bound_theta,
            bound_x=bound_x,
            max_force=max_force,
            dt=dt,
            max_steps=max_steps,
            init_noise=init_noise,
            render_mode=render_mode,
            bound_theta_dot=bound_theta_dot,
            bound_x_dot=bound_x_dot,
        )


def random_transitions(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` one-step transitions of the default cart-pole from states uniform in the bounds
    (velocities in +-1) under uniform random actions: data to fit or probe a reward model.

    :return: states ``(n, 4)``, actions ``(n, 1)`` (float32) and reward vectors ``(n, 2)``
    """
    env = MOCartPoleEnv()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    states = rng.uniform(-1.0, 1.0, size=(n, 4)) * np.array([env.bound_theta, 1.0, env.bound_x, 1.0])
    actions = rng.uniform(-1.0, 1.0, size=(n, 1)).astype(np.float32)
    rewards = []
    for state, action in zip(states, actions):
        env.state = state.copy()
        rewards.append(env.step(action)[1])
    return states, actions, np.array(rewards)


def _draw_cartpole(
    state: np.ndarray, bound_x: float, half_length: float, width: int = 400, height: int = 200
) -> np.ndarray:
    """A plain side view: rail with its bounds, the cart and the pole, as an RGB array."""
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    scale = (width * 0.45) / (bound_x + 2 * half_length)
    cx0, rail_y = width // 2, int(height * 0.75)
    img[rail_y, :] = (0, 0, 0)
    for bound in (-bound_x, bound_x):
        img[rail_y - 30 : rail_y + 5, int(cx0 + bound * scale)] = (200, 0, 0)
    theta, _, x, _ = state
    cart_x = int(cx0 + x * scale)
    img[rail_y - 12 : rail_y, max(cart_x - 20, 0) : min(cart_x + 20, width)] = (60, 60, 160)
    tip = np.array([np.sin(theta), np.cos(theta)]) * 2 * half_length * scale
    for t in np.linspace(0.0, 1.0, 200):
        px, py = int(cart_x + t * tip[0]), int(rail_y - 12 - t * tip[1])
        if 0 <= px < width - 2 and 0 <= py < height - 2:
            img[py : py + 3, px : px + 3] = (180, 120, 40)
    return img
