"""Soft-finger palpation: press a tissue target along its normal with a tendon-driven finger (Pan et al. 2019, §4.2).

The paper's finger and tissue models were fitted to lab data that is not published; this module is a documented
physical surrogate with the paper's interface (7 states, 7 velocity actions, 50 steps, four objectives).

**Frames and units.** The *target frame* has its origin at the target point ``TiO`` on the tissue surface and its
``z`` axis along the outward surface normal. The robot's tool centre point (TCP) is configured, as UR controllers
allow, at the tip of the *straight, unloaded* finger; the TCP frame's ``z`` axis points from that tip back towards
the flange, so the zero orientation holds the straight finger pressing straight down the normal. Orientation is
``R = Rz(yaw) Ry(pitch) Rx(roll)`` (roll, pitch, yaw about the fixed target axes). Internally everything is SI
(m, rad, N); the *observation* is in millimetres and degrees so that every entry is O(1-30) for the networks::

    obs = (x, y, z [mm], roll, pitch, yaw [deg], c [mm])

where ``c <= 0`` is the cable (tendon) length measured from its length with the finger straight.

**Finger** (tendon-driven, constant curvature). The compliant section of length ``L`` starts at the base
``b = (0, 0, L)`` (TCP frame) and bends towards ``+x_TCP`` when the tendon, at offset ``r`` from the neutral axis,
is retracted: the bend angle is ``theta = -c / r`` in ``[0, theta_max]`` (``c`` clipped to ``[-r theta_max, 0]``:
a tendon can pull but not push). Unloaded tip position, pressing direction (tip tangent) and bending normal, in
the TCP frame::

    q(theta) = (L (1 - cos theta) / theta, 0, L (1 - sin theta / theta))
    t(theta) = (sin theta, 0, -cos theta)          e(theta) = (cos theta, 0, sin theta)

and in the target frame ``p0 = p_TCP + R q``, ``t0 = R t``, ``e0 = R e``.

**Tissue** (convex, Hertz contact). A sphere of radius ``R_t`` centred at ``(0, 0, -R_t)``. The kinematic
penetration of the unloaded tip is ``delta = R_t - |p0 - centre|`` and the contact normal is
``n = (p0 - centre) / |p0 - centre|``. The tissue answers a penetration ``delta_t`` with the Hertz force of a
spherical fingertip (radius ``rho``) on a sphere::

    F_t(delta_t) = k_t delta_t^1.5,   k_t = 4/3 E / (1 - nu^2) sqrt(R_t rho / (R_t + rho))

**Finger compliance and buckling.** The finger and the tissue act as springs in series along ``n``: ``delta =
delta_t + s`` with ``F = F_t(delta_t) = F_f(s)``, solved for ``F`` by bisection (``F`` is continuous and strictly
increasing in ``delta``). The finger is a column clamped at its base and free (frictionless) at the tip, whose
Euler load ``P0 = pi^2 EI / (4 L^2)`` is lowered by its pre-curvature (an imperfection):
``P_cr(theta) = P0 / (1 + theta / theta_b)``. Its axial law is linear with stiffness ``k_f`` up to ``P_cr`` and
with the much smaller post-buckling stiffness ``k_b`` beyond::

    F_f(s) = k_f s                               for F <= P_cr  (straight branch)
    F_f(s) = P_cr + k_b (s - P_cr / k_f)         for F >  P_cr  (buckled branch)

On the buckled branch the finger snaps into its first (cantilever) mode towards its bending side: the tip jumps
sideways by ``w0`` and then deflects as the elastica's ``w = w0 + (4 / pi) sqrt(L (s - P_cr / k_f))``, and the
pressing direction turns by the mode's end slope ``psi = pi w / (2 L)``. The loaded tip and pressing direction are
``p = p0 + s n + w e_t`` (``e_t``: ``e0`` projected on the tissue's tangent plane) and
``t = cos(psi) t0 + sin(psi) e0``. The straight finger (``P0`` = 8 N > ``bound_F``) reaches the force bound
before it buckles; a flexed one does not (``P_cr`` = 4.4 N at ``theta`` = 0.2 rad, 3.6 N at 0.3 rad): pulling
the tendon while pressing makes the finger snap sideways, usually out of the ``dn`` bound (the paper: "the soft
finger undergoes bucklings when the actuation forces change beyond certain limits"). The contact is quasi-static,
a function of the 7 observed values (no hysteresis), so the task stays Markov; ``F`` itself is not observed.

**Measured quantities** (all in ``info`` every step): ``force`` ``F``; ``d`` the signed normal distance of the tip
to the surface (``-delta_t`` in contact, ``-delta`` before); ``dn = |(p_x, p_y)|`` the distance of the tip from the
normal line through the target; ``d_alpha = arccos(-t_z)`` the angle between the pressing direction and the
(inward) target normal; ``buckled``; ``in_band`` (the success condition at this step).

**Dynamics.** ``action`` in ``[-1, 1]^7`` is scaled by per-dimension velocity limits ``v_max = (v_lin, v_lin,
v_lin, w_ang, w_ang, w_ang, v_c)`` (TCP velocity, Euler-angle rates, cable velocity) and integrated with the
control period ``dt`` (explicit Euler, exact for constant velocities): ``s <- s + dt v_max a``, then clipped to
the cable's range and to the TCP workspace box (``|x|, |y| <= 50`` mm, ``-30 <= z <= 100`` mm, Euler angles within
``+-90`` deg), which is also the observation space; at the default limits no start can reach its faces in 50
steps.

**Rewards** (paper eq. 15-16, computed on the state after the step, in the order of ``reward_space``)::

    rF = 1 + exp(-10 |F - Fd| / bound_F)    if F > 0 (contact)        in (1, 2]
    rF = exp(-3 max(d, 0) / d_begin)          if F = 0 (before contact) in (0, 1], 1 only at touch (d = 0)
    rn = exp(-10 dn / bound_n)      r_alpha = exp(-10 d_alpha / bound_alpha)      ra = exp(-10 |a_TCP|)

``a_TCP`` is the first six components of the clipped action in the scaled ``[-1, 1]`` units (so moving the TCP at
full speed along one axis gives ``ra = e^-10``). The paper's pre-contact term ``exp(-10 |d - d_begin| / d_begin)``
is garbled: it is 1 at the start and *falls* as the finger approaches. We keep its exponential form and its
normalisation by ``d_begin`` but measure the distance still to go, ``d``, so the reward grows to 1 at touch and the
contact branch (> 1) continues it; the rate 3 instead of 10 keeps the gradient visible over the whole approach
(``e^-3 = 0.05`` at the start, ``0.22`` half-way). The formulas also apply on a failing step, where the violated
objective is already small (``rn, r_alpha < e^-10``; ``rF ~ 1`` past ``bound_F``).

**Episode.** 50 steps. It *fails* (``terminated``) as soon as ``F > bound_F``, ``dn > bound_n`` or
``d_alpha > bound_alpha``. It is *not* ended by success: the rewards are positive, so ending on success would
teach an agent to hover short of it; instead the finger must reach and hold the force, and on the last step
``info["is_success"]`` is True iff ``|F - Fd| < 0.15 Fd`` there (within the bounds, since the episode did not
fail); a failing step sets it False. ``info["in_band"]`` gives the same condition at every step.

**Reset noise** (uniform, from ``reset(seed=...)``): tip lateral offset ``+-position_noise`` in x and y; tip normal
distance ``d_begin +- position_noise``; bend ``theta`` in ``[0, 0.1]`` rad; roll, yaw and the pitch misalignment
(about the aligned pitch ``theta``) ``+-angle_noise``. The TCP pose is then computed from that tip pose;
``reset`` returns the same physical quantities in its ``info`` as ``step``.

**Dangerous region** (``state_bounds``, observation units): ``|x|, |y| <= bound_n`` and ``|roll|, |pitch| <=
bound_alpha``; z, yaw and cable unbounded. ``dn`` and ``d_alpha`` are functions of the whole pose, not single state
variables; these per-axis bounds are exact for the straight unloaded finger (then the tip is the TCP and the tilt
is the pressing angle) and approximate otherwise (a bend ``theta`` moves the tip by about ``L theta / 2``). ``F``
is not a state variable and is left to the reward model.

Constants (class attributes, SI):

======================  ========================  ===================================================================
``L``                   0.05 m                    length of the compliant section
``r``                   0.006 m                   tendon offset from the neutral axis
``theta_max``           1.0 rad                   largest bend (cable range ``r theta_max`` = 6 mm)
``k_f``                 1000 N/m                  axial stiffness of the straight finger (3 mm at 3 N)
``k_b``                 150 N/m                   post-buckling axial stiffness
``EI``                  8.1e-3 N m^2              bending stiffness, gives ``P0 = pi^2 EI / (4 L^2)`` = 8.0 N
``theta_b``             0.25 rad                  pre-curvature that halves the buckling load
``w0``                  3 mm                      sideways snap of the tip at buckling
``R_t``                 0.04 m                    tissue radius of curvature (convex)
``rho``                 0.008 m                   fingertip radius
``E``, ``nu``           150 kPa, 0.45             tissue (silicone phantom) modulus and Poisson ratio, ``k_t`` =
                                                  2.05e4 N/m^1.5: 2.8 mm penetration at 3 N
``approach_rate``       3                         rate of the pre-contact ``rF`` (see the rewards)
``success_tolerance``   0.15                      success band ``|F - Fd| < 0.15 Fd`` (the paper's)
``max_initial_bend``    0.1 rad                   reset bend drawn from ``[0, 0.1]``
workspace               see the dynamics          TCP box, the observation space's bounds
======================  ========================  ===================================================================

Constructor defaults (all configurable): ``d_begin`` 0.015 m (0.020 and 0.025 are the paper's harder variants),
``Fd`` 3 N, ``bound_F`` 6 N, ``bound_n`` 5 mm, ``bound_alpha`` 0.3 rad, ``dt`` 0.1 s, ``v_lin`` 8 mm/s,
``w_ang`` 0.2 rad/s, ``v_c`` 2 mm/s, ``position_noise`` 1 mm, ``angle_noise`` 0.05 rad, 50 steps. With them the
TCP must travel ``d + 5.8`` mm to press with 3 N (2.8 mm in the tissue, 3 mm of finger compression) at 0.8 mm a
step: :func:`proportional_controller` (a deadbeat proportional law on the known geometry) first enters the force
band at step 24-27 from 15 mm, 31-33 from 20 mm and 37-39 from 25 mm and succeeds in 20 of 20 seeded episodes at
each distance, so the harder starts leave little time to correct; uniformly random actions succeed in none of 100
episodes and fail (leave a bound) in about three quarters of them.

This class is the MO-Gymnasium form (vector reward ``(rF, rn, r_alpha, ra)``, ``reward_space``);
``sb3_rlap/Palpation-v0`` wraps it in MO-Gymnasium's ``LinearReward`` with unit weights (scalar
``rF + rn + r_alpha + ra``, vector in ``info["vector_reward"]``) so that Stable-Baselines3 trains on it directly.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Observation = SI state times this (metres -> millimetres, radians -> degrees).
OBS_SCALE = np.array([1e3, 1e3, 1e3, 180.0 / np.pi, 180.0 / np.pi, 180.0 / np.pi, 1e3])


def euler_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)``.

    :param roll: rotation about x in radians
    :param pitch: rotation about y in radians
    :param yaw: rotation about z in radians
    :return: the 3x3 rotation matrix
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _arc_point(length: float, angle: float) -> tuple[float, float]:
    """Lateral and axial offset of the end of a constant-curvature arc of ``length`` turning by ``angle``."""
    half_sinc = float(np.sinc(angle / (2.0 * np.pi)))
    return length * 0.5 * angle * half_sinc**2, length * float(np.sinc(angle / np.pi))


class MOPalpationEnv(gym.Env):
    """A tendon-driven soft finger on a robot's TCP presses a convex tissue target along its normal.

    Four objectives, in this order: force ``rF`` (primary), normal distance ``rn``, angle ``r_alpha`` and small TCP
    motion ``ra``. See the module docstring for the model, its constants and the rewards.

    :param d_begin: normal distance of the fingertip to the tissue at reset, in metres
    :param desired_force: desired pressing force ``Fd`` in newtons
    :param bound_force: force bound in newtons; ``F > bound_force`` ends the episode (failure)
    :param bound_normal: bound on ``dn`` in metres; ``dn > bound_normal`` ends the episode (failure)
    :param bound_angle: bound on ``d_alpha`` in radians; ``d_alpha > bound_angle`` ends the episode (failure)
    :param dt: control period in seconds
    :param max_linear_speed: TCP speed per axis for ``|action| = 1``, in m/s
    :param max_angular_speed: Euler-angle rate for ``|action| = 1``, in rad/s
    :param max_cable_speed: cable speed for ``|action| = 1``, in m/s
    :param max_steps: episode length (truncation)
    :param position_noise: half-width of the uniform reset noise on the tip position, in metres
    :param angle_noise: half-width of the uniform reset noise on roll, pitch and yaw, in radians
    :param render_mode: ``None`` or ``"rgb_array"``
    :param max_lateral_speed: TCP speed along the target's x and y axes for ``|action| = 1``, in m/s; ``None``
        (default): ``max_linear_speed`` on all three axes
    :param obs_scale: observation = SI state times this, per dimension (default :data:`OBS_SCALE`: millimetres
        and degrees); ``state_bounds`` and the observation space are in the same units
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (as gym.Env)

    # Finger (tendon-driven compliant section).
    finger_length = 0.05
    tendon_offset = 0.006
    max_bend = 1.0
    finger_stiffness = 1000.0
    post_buckling_stiffness = 150.0
    bending_stiffness = 8.1e-3
    imperfection_bend = 0.25
    snap_deflection = 0.003
    # Tissue (convex sphere, Hertz contact).
    tissue_radius = 0.04
    tip_radius = 0.008
    tissue_modulus = 150e3
    tissue_poisson = 0.45
    # Pre-contact reward rate and reset bend range.
    approach_rate = 3.0
    max_initial_bend = 0.1
    success_tolerance = 0.15
    # TCP workspace box (target frame), the observation space's bounds.
    workspace_lateral = 0.05
    workspace_floor = -0.03
    workspace_ceiling = 0.1

    def __init__(
        self,
        d_begin: float = 0.015,
        desired_force: float = 3.0,
        bound_force: float = 6.0,
        bound_normal: float = 0.005,
        bound_angle: float = 0.3,
        dt: float = 0.1,
        max_linear_speed: float = 0.008,
        max_angular_speed: float = 0.2,
        max_cable_speed: float = 0.002,
        max_steps: int = 50,
        position_noise: float = 0.001,
        angle_noise: float = 0.05,
        render_mode: str | None = None,
        obs_scale: np.ndarray | list[float] | None = None,
        max_lateral_speed: float | None = None,
    ) -> None:
        super().__init__()
        positive = {
            "d_begin": d_begin,
            "desired_force": desired_force,
            "bound_normal": bound_normal,
            "bound_angle": bound_angle,
            "dt": dt,
            "max_linear_speed": max_linear_speed,
            "max_angular_speed": max_angular_speed,
            "max_cable_speed": max_cable_speed,
        }
        for name, value in positive.items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not bound_force > (1.0 + self.success_tolerance) * desired_force:
            raise ValueError(
                f"bound_force ({bound_force!r}) must exceed (1 + {self.success_tolerance}) * desired_force "
                f"({desired_force!r}), or success would be impossible"
            )
        if int(max_steps) != max_steps or max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        if not 0 <= position_noise < d_begin:
            raise ValueError(
                f"position_noise must be in [0, d_begin) so that no reset starts in contact, got {position_noise!r}"
            )
        if d_begin + position_noise + self.finger_length * self.max_initial_bend >= self.workspace_ceiling:
            raise ValueError(f"d_begin + position_noise must stay below the workspace ceiling, got {d_begin!r}")
        if not 0 <= angle_noise < bound_angle:
            raise ValueError(f"angle_noise must be in [0, bound_angle), got {angle_noise!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.d_begin = float(d_begin)
        self.desired_force = float(desired_force)
        self.bound_force = float(bound_force)
        self.bound_normal = float(bound_normal)
        self.bound_angle = float(bound_angle)
        self.dt = float(dt)
        self.max_steps = int(max_steps)
        self.position_noise = float(position_noise)
        self.angle_noise = float(angle_noise)
        self.render_mode = render_mode
        self.obs_scale = OBS_SCALE.copy() if obs_scale is None else np.asarray(obs_scale, dtype=float).reshape(7)
        if not np.all(np.isfinite(self.obs_scale) & (self.obs_scale > 0)):
            raise ValueError(f"obs_scale must be 7 finite numbers > 0, got {obs_scale!r}")
        lateral_speed = max_linear_speed if max_lateral_speed is None else max_lateral_speed
        if not (np.isfinite(lateral_speed) and lateral_speed > 0):
            raise ValueError(f"max_lateral_speed must be None or a finite number > 0, got {max_lateral_speed!r}")
        speeds = [lateral_speed] * 2 + [max_linear_speed] + [max_angular_speed] * 3 + [max_cable_speed]
        self.max_velocities = np.array(speeds, dtype=float)

        e_star = self.tissue_modulus / (1.0 - self.tissue_poisson**2)
        r_eff = self.tissue_radius * self.tip_radius / (self.tissue_radius + self.tip_radius)
        self.tissue_stiffness = 4.0 / 3.0 * e_star * math.sqrt(r_eff)
        self.euler_load = math.pi**2 * self.bending_stiffness / (4.0 * self.finger_length**2)

        cable_range = self.tendon_offset * self.max_bend
        self.workspace = np.array(
            [
                [-self.workspace_lateral] * 2 + [self.workspace_floor] + [-math.pi / 2] * 3 + [-cable_range],
                [self.workspace_lateral] * 2 + [self.workspace_ceiling] + [math.pi / 2] * 3 + [0.0],
            ]
        )
        self._obs_bounds = (self.workspace * self.obs_scale).astype(np.float32)
        self.observation_space = spaces.Box(self._obs_bounds[0], self._obs_bounds[1], dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(7,), dtype=np.float32)
        self.reward_space = spaces.Box(
            low=np.zeros(4, dtype=np.float32), high=np.array([2.0, 1.0, 1.0, 1.0], dtype=np.float32), dtype=np.float32
        )
        self.reward_dim = 4
        # Dangerous region for RLAP, in observation units (see the module docstring).
        bn, ba = self.bound_normal * self.obs_scale[:2], self.bound_angle * self.obs_scale[3:5]
        high = np.array([bn[0], bn[1], np.inf, ba[0], ba[1], np.inf, np.inf])
        self.state_bounds = np.stack([-high, high])
        self.state = np.zeros(7)
        self.steps = 0
        self._last: dict[str, Any] = self.contact_state(self.state)
        self._last_action = np.zeros(7)

    # ------------------------------------------------------------------ model
    def bend(self, cable: float) -> float:
        """Bend angle ``theta = -c / r`` of the finger for cable length ``c`` (clipped to the tendon's range)."""
        return float(np.clip(-cable / self.tendon_offset, 0.0, self.max_bend))

    def critical_load(self, bend: float) -> float:
        """Buckling load ``P_cr(theta) = P0 / (1 + theta / theta_b)`` in newtons."""
        return self.euler_load / (1.0 + bend / self.imperfection_bend)

    def compression(self, force: float, bend: float = 0.0) -> float:
        """Axial compression ``s`` of the finger under ``force`` (inverse of ``F_f``)."""
        p_cr = self.critical_load(bend)
        if force <= p_cr:
            return force / self.finger_stiffness
        return p_cr / self.finger_stiffness + (force - p_cr) / self.post_buckling_stiffness

    def kinematic_depth(self, force: float, bend: float = 0.0) -> float:
        """Penetration ``delta`` of the unloaded tip at which the contact force equals ``force``."""
        return (force / self.tissue_stiffness) ** (2.0 / 3.0) + self.compression(force, bend)

    def solve_contact(self, depth: float, bend: float = 0.0) -> dict[str, float | bool]:
        """Quasi-static contact for a kinematic penetration ``depth`` (m) of the unloaded tip.

        :param depth: ``delta``; no contact if ``<= 0``
        :param bend: the finger's bend angle ``theta`` (sets the buckling load)
        :return: ``force`` F, ``tissue_depth`` delta_t, ``compression`` s, ``deflection`` w (sideways tip
            displacement), ``rotation`` psi (turn of the pressing direction) and ``buckled``
        """
        if depth <= 0.0:
            zero = {"force": 0.0, "tissue_depth": 0.0, "compression": 0.0, "deflection": 0.0, "rotation": 0.0}
            return {**zero, "buckled": False}
        p_cr = self.critical_load(bend)
        s_cr = p_cr / self.finger_stiffness
        if depth <= s_cr:
            finger_force = self.finger_stiffness * depth
        else:
            finger_force = p_cr + self.post_buckling_stiffness * (depth - s_cr)
        lo, hi = 0.0, min(self.tissue_stiffness * depth**1.5, finger_force)
        for _ in range(60):  # kinematic_depth(F) is strictly increasing in F
            mid = 0.5 * (lo + hi)
            if self.kinematic_depth(mid, bend) < depth:
                lo = mid
            else:
                hi = mid
        force = 0.5 * (lo + hi)
        compression = self.compression(force, bend)
        buckled = force > p_cr
        deflection = 0.0
        if buckled:
            post = max(compression - s_cr, 0.0)
            deflection = self.snap_deflection + 4.0 / math.pi * math.sqrt(self.finger_length * post)
        return {
            "force": force,
            "tissue_depth": depth - compression,
            "compression": compression,
            "deflection": deflection,
            "rotation": math.pi * deflection / (2.0 * self.finger_length),
            "buckled": buckled,
        }

    def contact_state(self, state: np.ndarray) -> dict[str, Any]:
        """Fingertip pose and contact for a 7-dim SI state ``(x, y, z, roll, pitch, yaw, c)``.

        :return: the physical quantities (``force``, ``d``, ``dn``, ``d_alpha``, ``buckled``, ``deflection``,
            ``compression``, ``bend``) and the vectors ``tip``, ``axis`` (pressing direction), ``normal``
            (contact normal), ``lateral`` (tangential buckling direction) and ``base`` (finger base)
        """
        pose = np.asarray(state, dtype=float)
        bend = self.bend(pose[6])
        rot = euler_to_matrix(*pose[3:6])
        lateral, axial = _arc_point(self.finger_length, bend)
        tip0 = pose[:3] + rot @ np.array([lateral, 0.0, self.finger_length - axial])
        axis0 = rot @ np.array([math.sin(bend), 0.0, -math.cos(bend)])
        side = rot @ np.array([math.cos(bend), 0.0, math.sin(bend)])
        rel = tip0 - np.array([0.0, 0.0, -self.tissue_radius])
        dist = float(np.linalg.norm(rel))
        normal = rel / dist
        depth = self.tissue_radius - dist
        contact = self.solve_contact(depth, bend)
        tangential = side - float(side @ normal) * normal
        tangential /= max(float(np.linalg.norm(tangential)), 1e-12)
        tip = tip0 + contact["compression"] * normal + contact["deflection"] * tangential
        psi = contact["rotation"]
        axis = math.cos(psi) * axis0 + math.sin(psi) * side
        return {
            "force": float(contact["force"]),
            "d": float(-contact["tissue_depth"]) if depth > 0 else float(-depth),
            "dn": float(math.hypot(tip[0], tip[1])),
            "d_alpha": float(math.acos(float(np.clip(-axis[2], -1.0, 1.0)))),
            "buckled": bool(contact["buckled"]),
            "deflection": float(contact["deflection"]),
            "compression": float(contact["compression"]),
            "bend": bend,
            "tip": tip,
            "axis": axis,
            "normal": normal,
            "lateral": tangential,
            "base": pose[:3] + rot @ np.array([0.0, 0.0, self.finger_length]),
        }

    def state_from_obs(self, obs: np.ndarray) -> np.ndarray:
        """SI state ``(m, rad)`` from an observation (by default ``(mm, deg)``; see ``obs_scale``)."""
        return np.asarray(obs, dtype=float) / self.obs_scale

    def _obs(self) -> np.ndarray:
        obs = (self.state * self.obs_scale).astype(np.float32)
        return np.clip(obs, self._obs_bounds[0], self._obs_bounds[1])

    def _info(self, quantities: dict[str, Any]) -> dict[str, Any]:
        keys = ("force", "d", "dn", "d_alpha", "buckled")
        info = {key: quantities[key] for key in keys}
        info["in_band"] = bool(self._in_band(quantities))
        return info

    def _failed(self, q: dict[str, Any]) -> bool:
        return bool(q["force"] > self.bound_force or q["dn"] > self.bound_normal or q["d_alpha"] > self.bound_angle)

    def _in_band(self, q: dict[str, Any]) -> bool:
        inside = abs(q["force"] - self.desired_force) < self.success_tolerance * self.desired_force
        return bool(inside and not self._failed(q))

    def _rewards(self, q: dict[str, Any], action: np.ndarray) -> np.ndarray:
        if q["force"] > 0.0:
            r_force = 1.0 + math.exp(-10.0 * abs(q["force"] - self.desired_force) / self.bound_force)
        else:
            r_force = math.exp(-self.approach_rate * max(q["d"], 0.0) / self.d_begin)
        r_normal = math.exp(-10.0 * q["dn"] / self.bound_normal)
        r_angle = math.exp(-10.0 * q["d_alpha"] / self.bound_angle)
        r_action = math.exp(-10.0 * float(np.linalg.norm(action[:6])))
        return np.array([r_force, r_normal, r_angle, r_action], dtype=np.float32)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        rng, pn, an = self.np_random, self.position_noise, self.angle_noise
        bend = float(rng.uniform(0.0, self.max_initial_bend))
        roll, pitch_error, yaw = rng.uniform(-an, an, size=3)
        tip_x, tip_y = rng.uniform(-pn, pn, size=2)
        d0 = self.d_begin + float(rng.uniform(-pn, pn))
        radius = self.tissue_radius
        tip_z = -radius + math.sqrt((radius + d0) ** 2 - tip_x**2 - tip_y**2)
        rot = euler_to_matrix(roll, bend + pitch_error, yaw)
        lateral, axial = _arc_point(self.finger_length, bend)
        tcp = np.array([tip_x, tip_y, tip_z]) - rot @ np.array([lateral, 0.0, self.finger_length - axial])
        self.state = np.concatenate([tcp, [roll, bend + pitch_error, yaw, -bend * self.tendon_offset]])
        self.steps = 0
        self._last = self.contact_state(self.state)
        self._last_action = np.zeros(7)
        return self._obs(), self._info(self._last)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool, dict]:
        act = np.clip(np.asarray(action, dtype=float).reshape(7), -1.0, 1.0)
        state = self.state + self.dt * self.max_velocities * act
        self.state = np.clip(state, self.workspace[0], self.workspace[1])
        self.steps += 1
        q = self.contact_state(self.state)
        self._last, self._last_action = q, act
        terminated = self._failed(q)
        truncated = not terminated and self.steps >= self.max_steps
        info = self._info(q)
        if terminated or truncated:
            info["is_success"] = bool(info["in_band"])
        return self._obs(), self._rewards(q, act), terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        return self._draw()

    def _draw(self, width: int = 640, height: int = 420) -> np.ndarray:
        """Side view (target x-z plane, millimetres): tissue, allowed band, finger, TCP and the contact force."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        q, state, mm = self._last, self.state, 1e3
        fig = Figure(figsize=(width / 100, height / 100), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0.08, 0.11, 0.64, 0.76))
        ax.set_xlim(-30, 30)
        ax.set_ylim(-20, 40)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm] (side view of the x-z plane)", fontsize=8)
        ax.set_ylabel("z along the target normal [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
        bn = self.bound_normal * mm
        ax.axvspan(-bn, bn, color=(0.86, 0.95, 0.86), zorder=0, label="allowed |dn| <= bound_n")
        # Tissue: the sphere's section, indented by the Hertz penetration around the tip.
        radius = self.tissue_radius * mm
        xs = np.linspace(-30.0, 30.0, 241)
        surface = -radius + np.sqrt(np.maximum(radius**2 - xs**2, 0.0))
        tip = q["tip"] * mm
        if q["force"] > 0:
            dent = -q["d"] * mm
            r_eff = self.tissue_radius * self.tip_radius / (self.tissue_radius + self.tip_radius) * mm
            spread = math.sqrt(r_eff * dent) + 1.0  # the Hertz contact radius sqrt(R_eff delta_t), plus 1 mm
            surface = surface - dent * np.exp(-(((xs - tip[0]) / spread) ** 2))
        ax.fill_between(xs, surface, -20.0, color=(0.96, 0.76, 0.76), zorder=1, label="tissue")
        ax.plot(xs, surface, color=(0.75, 0.35, 0.35), lw=1, zorder=1)
        ax.plot([0, 0], [-20, 40], "--", color="green", lw=1, zorder=2, label="target normal")
        ax.plot([0], [0], "o", color="darkgreen", ms=5, zorder=2, label="target TiO")
        # Finger body: the loaded arc, displacements blended along its length (compression linear, buckling mode).
        bend, rot = q["bend"], euler_to_matrix(*state[3:6])
        points = []
        for u in np.linspace(0.0, 1.0, 40):
            lateral, axial = _arc_point(u * self.finger_length, u * bend)
            p = q["base"] + rot @ np.array([lateral, 0.0, -axial])
            mode = (1.0 - math.cos(0.5 * math.pi * u)) * q["deflection"]
            points.append((p + u * q["compression"] * q["normal"] + mode * q["lateral"]) * mm)
        body = np.array(points)
        ax.plot(
            body[:, 0],
            body[:, 2],
            "-",
            color=(0.95, 0.55, 0.1),
            lw=9,
            solid_capstyle="round",
            zorder=3,
            label="soft finger",
        )
        ax.plot([tip[0]], [tip[2]], "o", color="saddlebrown", ms=6, zorder=4, label="tip")
        tcp = state[:3] * mm
        ax.plot([tcp[0]], [tcp[2]], "x", color="blue", ms=8, mew=2, zorder=5, label="TCP")
        if q["force"] > 0:  # the force on the tissue, 2.5 mm per newton
            arrow = -q["normal"] * 2.5 * q["force"]
            ax.annotate(
                "",
                xy=(tip[0] + arrow[0], tip[2] + arrow[2]),
                xytext=(tip[0], tip[2]),
                zorder=6,
                annotation_clip=False,
                arrowprops={"arrowstyle": "-|>", "color": "red", "lw": 2.5},
            )
            ax.plot([], [], "-", color="red", lw=2.5, label="force on tissue (2.5 mm/N)")
        status = "   BUCKLED" if q["buckled"] else ""
        ax.set_title(
            f"step {self.steps}   F = {q['force']:.2f} N (Fd = {self.desired_force:g} N)   d = {q['d'] * mm:.1f} mm\n"
            f"dn = {q['dn'] * mm:.2f} mm   d_alpha = {math.degrees(q['d_alpha']):.1f} deg{status}",
            fontsize=9,
        )
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()


class MOPalpationV1Env(MOPalpationEnv):
    """Palpation-v1: v0 with the constants closest to the paper's DDPG level (``docs/calibration.md``).

    Registered as ``sb3_rlap/mo-palpation-v1`` (this class) and ``sb3_rlap/Palpation-v1`` (scalarised). Only two
    constructor defaults differ from :class:`MOPalpationEnv` (v0): ``bound_normal = 10 mm`` (v0: 5 mm) and
    ``max_angular_speed = 0.05 rad/s`` (v0: 0.2 rad/s). The target was the paper's DDPG at SR ~0.17 after 10000
    steps; no candidate of the DDPG-only search (``benchmarks/calibration/calibrate_palpation.py``) reached an SR
    above 0, so v1 is the candidate whose DDPG ER came closest to the paper's 3.37: 4.32 (std 2.46) over 10
    seeds, SR 0, against v0's 1.60. Every argument can still be overridden.
    """

    def __init__(self, bound_normal: float = 0.01, max_angular_speed: float = 0.05, **kwargs: Any) -> None:
        super().__init__(bound_normal=bound_normal, max_angular_speed=max_angular_speed, **kwargs)


def proportional_controller(obs: np.ndarray, env: gym.Env, gain: float = 1.0) -> np.ndarray:
    """A proportional law on the known geometry: release the tendon, align the finger, press to ``Fd``.

    It drives the TCP to ``x = y = 0``, roll = pitch = 0 (yaw is left alone: it does not matter for the straight
    finger) and to the height at which the straight finger's kinematic penetration gives ``Fd``, and the cable to
    its straight-finger length; each command is the remaining error divided by what one step can do at full speed
    (``gain = 1`` is deadbeat), clipped to ``[-1, 1]``.

    :param obs: the env's observation
    :param env: the palpation env (any wrapper of it)
    :param gain: proportional gain in steps^-1
    :return: the action
    """
    base: MOPalpationEnv = env.unwrapped  # type: ignore[assignment]
    state = base.state_from_obs(obs)
    target = np.zeros(7)
    target[2] = -base.kinematic_depth(base.desired_force)
    target[5] = state[5]
    return np.clip(gain * (target - state) / (base.max_velocities * base.dt), -1.0, 1.0).astype(np.float32)


class MOPalpationV2Env(MOPalpationV1Env):
    """Palpation-v2: the paper's success and its confined area (``docs/palpation.md``).

    Registered as ``sb3_rlap/mo-palpation-v2`` (this class) and ``sb3_rlap/Palpation-v2`` (scalarised). The physics
    and rewards are v1's. One constant differs, from the DDPG-only calibration to the paper's DDPG SR under the
    paper's success (``docs/calibration.md``): the TCP moves along the target's x and y at 2.75 mm/s
    (``max_lateral_speed``; v1: 8 mm/s on all three axes), along the normal still at 8 mm/s. Two other changes:

    - **Success is the paper's**: ``info["is_success"]`` on an episode's last step says whether the force band
      ``|F - Fd| < 0.15 Fd`` was *reached* inside the bounds at some step (the paper: "apply a force F ... within
      the confined moving space in less than 50 steps"), even if the episode failed later. The v0/v1 definition,
      in the band on the last step (reach and hold), is ``info["is_success_held"]``. Success does not end the
      episode (the rewards are positive: ending on success would teach an agent to hover short of it), and
      ``info["failure"]`` on the last step says whether a bound ended it, success or not.
    - **The dangerous region is on F, dn and d_alpha**, the quantities whose crossing ends the episode, as the
      paper's ``bound_f``, ``bound_n``, ``bound_alpha``: :meth:`danger_features` computes them from the
      observation with the env's own contact model (the contact is quasi-static, a function of the 7 observed
      values, so they are exact up to the observation's float32 rounding and its clipping to the workspace box),
      and ``feature_bounds`` holds ``+-bound`` for each (centred on 0, so a state is in danger from 80 % of the
      bound: F > 4.8 N, dn > 8 mm, d_alpha > 0.24 rad at v2's defaults). ``state_bounds`` bounds no raw dimension.
    """

    #: The columns of :meth:`danger_features`.
    FEATURES = ("force [N]", "dn [mm]", "d_alpha [deg]")

    def __init__(self, max_lateral_speed: float | None = 0.00275, **kwargs: Any) -> None:
        super().__init__(max_lateral_speed=max_lateral_speed, **kwargs)
        self.state_bounds = np.stack([np.full(7, -np.inf), np.full(7, np.inf)])
        bounds = np.array([self.bound_force, 1e3 * self.bound_normal, math.degrees(self.bound_angle)])
        self.feature_bounds = np.stack([-bounds, bounds])
        self._reached = False

    def danger_features(self, obs: np.ndarray) -> np.ndarray:
        """``(F [N], dn [mm], d_alpha [deg])`` of each observation, ``(n, 7) -> (n, 3)``, by the contact model."""
        rows = np.asarray(obs, dtype=float).reshape(-1, 7)
        values = np.empty((len(rows), 3))
        for i, row in enumerate(rows):
            q = self.contact_state(self.state_from_obs(row))
            values[i] = q["force"], 1e3 * q["dn"], math.degrees(q["d_alpha"])
        return values

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        self._reached = False
        return super().reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool, dict]:
        obs, rewards, terminated, truncated, info = super().step(action)
        self._reached = self._reached or info["in_band"]
        if terminated or truncated:
            info["is_success_held"] = info["is_success"]
            info["is_success"] = self._reached
            info["failure"] = terminated
        return obs, rewards, terminated, truncated, info
