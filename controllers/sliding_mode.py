"""Sliding-mode control with a boundary layer (``smc``): the field's common robust baseline.

    e = q − ρ,   s = ė + λ e,
    τ = g₀(q) [+ M(q)(ρ̈ − λ ė) + C(q, q̇) q̇] − K sat(s / φ),      sat(x) = clip(x, −1, 1),

per axis (diagonal λ, K, φ). g₀ is the torque that holds the nominal plant still at the measured posture (the
gravity feed-forward of PD, refreshed at ``relinearize_hz``); the bracket is the model part of the equivalent
control, M and C from the nominal reduced wrist model (``model_feedforward=False`` drops it: gravity only).
Outside the boundary layer |s| > φ the switching term K drives s to the layer at least as fast as
(K − |d|)/M for a torque disturbance |d| < K; inside, the law is the PD (K/φ)(ė + λ e), so the error is
bounded by |e| ≤ φ / λ in steady state instead of chattering. ``boundary_layer=0`` gives the discontinuous
K sign(s) (the chattering variant, for comparison).

Gains and how they were chosen (defaults, per axis):

- ``K = 1.5`` N·m: above the tremor torques of the presets (Parkinsonian ≈ 0.15 N·m RMS, peaks ≈ 0.5 N·m; the
  J. Biomech. Eng. multisine peaks ≈ 0.94 N·m) and the model error of the equivalent control (on TAWE-v1
  the exoskeleton links' inertia is not in M), well inside the torque limits (7 N·m the smallest).
- ``φ = 0.75`` rad/s, so that the layer's slope K/φ = 2 N·m·s/rad keeps the 500 Hz loop well damped: the
  discrete velocity loop gain (K/φ)·dt/M is 0.46 for the smallest wrist inertia (M₂₂ ≈ 0.0086 kg·m²), below
  the stability limit 2 and the ringing threshold 1; a thinner layer makes the sampled law chatter.
- ``λ = 25`` 1/s: the layer's stiffness λK/φ = 50 N·m/rad, five times PD's kp = 10, so the 3-8 Hz tremor
  band sees a stiffer wrist than with PD; λ is well above the voluntary band (< 2 Hz) so that s ≈ 0 gives
  e ≈ 0 there, and the sliding dynamics ė = −λ e settle in 1/λ = 40 ms.

Works on Wrist-v1 and TAWE-v1 (on TAWE the wrist torque goes to the J1/J2 motors through J_u⁻ᵀ of the nominal
model, ``plant.to_action`` after ``plant.linearize``, as PD). ρ̈ is the env's voluntary reference at the
current time, read from ``info["time"]`` when present, else the controller's own clock.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np


from .base import Controller
from .plant import NominalPlant, Refresh

if TYPE_CHECKING:
    from typing import Any

    import gymnasium
    import numpy.typing as npt


def _positive(name, value, allow_zero=False):
    gain = np.broadcast_to(np.asarray(value, float), (2,)).copy()
    if not np.all(np.isfinite(gain)) or np.any(gain < 0) or (not allow_zero and np.any(gain == 0)):
        bound = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be {bound} and finite (a scalar or one per axis), got {value!r}")
    return gain


class SlidingModeController(Controller):
    """Sliding-mode control with boundary layer (``smc``, see the module docstring).

    :param env: the wrist-gym env (assist).
    :param lam: λ, 1/s.
    :param k: K, N·m.
    :param boundary_layer: φ, rad/s (0: K sign(s)).
    :param model_feedforward: whether to add M(ρ̈ − λė) + C q̇ of the nominal model (False: gravity only).
    :param relinearize_hz: the refresh rate of g₀, M and C.
    :param model_params: keyword arguments of :class:`wrist_gym.Wrist` that override the env's plant (a mismatched
        model).
    :param spread: whether a refresh is spread over control steps (:class:`~wrist_gym.controllers.plant.Refresh`).
    """

    name = "smc"
    #: the sliding surface's rate, the switching gain and the boundary layer
    tunable = {"lam": (1.0, 100.0, "1/s"), "k": (0.1, 10.0, "N·m"), "boundary_layer": (0.05, 5.0, "rad/s")}

    def __init__(self, env: gymnasium.Env, lam: float = 25.0, k: float = 1.5, boundary_layer: float = 0.75,
                 model_feedforward: bool = True, relinearize_hz: float = 100.0,
                 model_params: dict[str, Any] | None = None, spread: bool = True) -> None:
        super().__init__(env)
        self.lam = _positive("lam", lam)
        self.k = _positive("k", k)
        self.boundary_layer = _positive("boundary_layer", boundary_layer, allow_zero=True)
        if not (np.isfinite(relinearize_hz) and relinearize_hz > 0):
            raise ValueError(f"relinearize_hz must be positive and finite, got {relinearize_hz!r}")
        self.model_feedforward = bool(model_feedforward)
        self.plant = NominalPlant(env, model_params)
        self.relinearize_every = max(1, int(round(1.0 / (relinearize_hz * self.dt))))
        # g₀, J_u, M and C of MuJoCo's nominal model (with the exo's links on TAWE-v1), refreshed in phases
        self.refresh = Refresh(self.plant, self.relinearize_every, "dynamics", spread=spread)

    def _reset(self):
        self._steps = 0
        self.refresh.reset()
        self._last_action = np.zeros(2)

    def switching(self, s: npt.ArrayLike) -> np.ndarray:
        """The switching term K sat(s/φ) per axis (K sign(s) where φ = 0).

        :param s: the sliding variable s = ė + λ e (2,).
        :returns: the switching torque (2,) in N·m.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.boundary_layer > 0, s / np.where(self.boundary_layer > 0, self.boundary_layer, 1.0),
                             np.sign(s))
        return self.k * np.clip(ratio, -1.0, 1.0)

    def _act(self, obs, info):
        q, dq, rho, drho = obs[:2], obs[2:4], obs[4:6], obs[6:8]
        self.refresh(self._steps, obs[:4], self._last_action)
        error, error_rate = q - rho, dq - drho
        s = error_rate + self.lam * error
        tau = self.plant.gravity - self.switching(s)
        if self.model_feedforward:
            t = float(info["time"]) if "time" in info else self.time
            ddrho = self.env.reference(t)[2]
            dynamics = self.plant.dynamics
            tau = tau + (dynamics.mass_matrix(q) @ (ddrho - self.lam * error_rate)
                         + dynamics.coriolis_matrix(q, dq) @ dq)
        action = np.clip(self.plant.to_action(tau), self.low, self.high)
        self._last_action = action
        self._steps += 1
        return action
