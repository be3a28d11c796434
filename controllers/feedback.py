"""PD with constant gravity feed-forward ([Samal2023]'s baseline), its BMFLC variant, and computed torque."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .base import Controller
from .bmflc import TremorEstimator, make_bmflc
from .plant import NominalPlant, Refresh

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    import gymnasium


def _gain(value):
    gain = np.broadcast_to(np.asarray(value, float), (2,)).copy()
    if np.any(gain < 0) or not np.all(np.isfinite(gain)):
        raise ValueError(f"gains must be non-negative and finite, got {value!r}")
    return gain


def _every(relinearize_hz, dt):
    if not (isinstance(relinearize_hz, (int, float)) and np.isfinite(relinearize_hz) and relinearize_hz > 0):
        raise ValueError(f"relinearize_hz must be a positive finite rate (Hz), got {relinearize_hz!r}")
    return max(1, int(round(1.0 / (relinearize_hz * dt))))


class PDController(Controller):
    """u = −Kp (q − ρ) − Kd (q̇ − ρ̇) + g₀ [− d̂], g₀ the gravity torque at the first reference posture (constant).

    With ``bmflc`` the estimated tremor torque is cancelled (``pd-bmflc``). On TAWE-v1 the wrist torque goes to the
    motors through J_u⁻ᵀ of the nominal model, refreshed at ``relinearize_hz``.

    :param env: the wrist-gym env (assist).
    :param kp: Kp, N·m/rad, a scalar or one per axis; default 10 (a stiff exoskeleton PD; the J. Biomech. Eng. passive
        PD is kp=0.1).
    :param kd: Kd, N·m·s/rad, a scalar or one per axis; default 0.5 (the passive PD: 0.075).
    :param gravity_feedforward: whether to add g₀.
    :param bmflc: a BMFLC preset (:func:`~wrist_gym.controllers.bmflc.make_bmflc`) whose tremor estimate is cancelled;
        None: none.
    :param bmflc_kwargs: overrides of the BMFLC preset.
    :param relinearize_hz: the refresh rate of the nominal model.
    :param model_params: keyword arguments of :class:`wrist_gym.Wrist` that override the env's plant (a mismatched
        model).
    :param spread: whether a refresh is spread over control steps (:class:`~wrist_gym.controllers.plant.Refresh`).
    :raises ValueError: for a ``relinearize_hz`` that is not a positive finite rate.
    """

    name = "pd"
    #: the assist task's gains, one for both axes (the paper's passive PD and this default inside the ranges)
    tunable = {"kp": (0.1, 100.0, "N·m/rad"), "kd": (0.01, 5.0, "N·m·s/rad")}

    def __init__(self, env: gymnasium.Env, kp: float | Sequence[float] = 10.0, kd: float | Sequence[float] = 0.5,
                 gravity_feedforward: bool = True, bmflc: str | None = None,
                 bmflc_kwargs: Mapping[str, Any] | None = None, relinearize_hz: float = 100.0,
                 model_params: dict[str, Any] | None = None, spread: bool = True) -> None:
        super().__init__(env)
        self.kp, self.kd = _gain(kp), _gain(kd)
        self.gravity_feedforward = bool(gravity_feedforward)
        self.plant = NominalPlant(env, model_params)
        self.estimator = None if bmflc is None else TremorEstimator(self.plant, make_bmflc(bmflc, **(bmflc_kwargs or {})))
        self.relinearize_every = _every(relinearize_hz, self.dt)
        self.name = "pd-bmflc" if bmflc else "pd"
        self.refresh = Refresh(self.plant, self.relinearize_every, self._level(), spread=spread)

    def _level(self):
        """What the refresh computes: the linear model for the BMFLC's predictor, else J_u (and g) only."""
        return "linear" if self.estimator is not None else "kinematics"

    def _reset(self):
        self._steps = 0
        self._gravity = None
        self.refresh.reset()
        self._last_action = np.zeros(2)
        if self.estimator is not None:
            self.estimator.reset()

    def _needs_model(self):
        return self.estimator is not None or self.plant.exo is not None

    def _wrist_torque(self, obs, info):
        q, dq, rho, drho = obs[:2], obs[2:4], obs[4:6], obs[6:8]
        return -self.kp * (q - rho) - self.kd * (dq - drho)

    def _act(self, obs, info):
        state = obs[:4]
        if self._gravity is None:               # constant feed-forward at the reference posture
            for _ in self.plant.phases(np.concatenate([obs[4:6], np.zeros(2)]), np.zeros(2), "kinematics"):
                pass
            self.plant.commit()
            self._gravity = self.plant.gravity.copy() if self.gravity_feedforward else np.zeros(2)
        if self._needs_model():
            self.refresh(self.step_index, state, self._last_action)
        tau = self._wrist_torque(obs, info) + self._feedforward(obs, info)
        if self.estimator is not None:
            self.estimator.observe(self.time, state)
            tau = tau - self.estimator.predict([self.time])[0]
        action = np.clip(self.plant.to_action(tau), self.low, self.high)
        if self.estimator is not None:
            self.estimator.remember(state, action)
        self._last_action = action
        self._steps += 1
        return action

    def _feedforward(self, obs, info):
        return self._gravity


class ComputedTorqueController(PDController):
    """[Wang2020] Eq. 25 with u_c = J_u^{-T}(M ρ̈ − C(q, q̇) ρ̇) plus gravity, M, C and g from MuJoCo's nominal model.

    M = Gᵀ M_full G and C from its Christoffel symbols (∂M/∂q from MuJoCo's M at consistently perturbed postures), g the
    projected bias force at zero velocity, all refreshed at ``relinearize_hz`` about the measured state (spread over
    steps, :class:`~wrist_gym.controllers.plant.Refresh`) and M carried to the current posture to first order
    (:class:`~wrist_gym.controllers.plant.ReducedDynamics`; a test checks them against the analytic reduced model). On
    TAWE-v1 they include the exoskeleton's links. ρ̈ comes from the environment's voluntary reference at the current
    time.

    :param env: the wrist-gym env (assist).
    :param kp: Kp, N·m/rad, a scalar or one per axis (as PD; the paper's Kp = I is accepted).
    :param kd: Kd, N·m·s/rad, a scalar or one per axis (as PD; the paper's Kd = I is accepted).
    :param model_params: keyword arguments of :class:`wrist_gym.Wrist` that override the env's plant (a mismatched
        model).
    :param relinearize_hz: the refresh rate of M, C and g.
    :param spread: whether a refresh is spread over control steps (:class:`~wrist_gym.controllers.plant.Refresh`).
    """

    name = "computed-torque"

    def __init__(self, env: gymnasium.Env, kp: float | Sequence[float] = 10.0, kd: float | Sequence[float] = 0.5,
                 model_params: dict[str, Any] | None = None, relinearize_hz: float = 100.0,
                 spread: bool = True) -> None:
        super().__init__(env, kp=kp, kd=kd, relinearize_hz=relinearize_hz, model_params=model_params, spread=spread)
        self.name = "computed-torque"

    def _level(self):
        return "dynamics"

    def _needs_model(self):
        return True

    def _feedforward(self, obs, info):
        q, dq = obs[:2], obs[2:4]
        rho, drho, ddrho = self.env.reference(self.time)
        # Eq. 31's u_c: computed_torque(dynamics, ..., kp=0, kd=0, gravity_compensation=False) (J_u = I here:
        # the plant's to_action applies J_u⁻ᵀ), written out without its generic gain/solve set-up (hot path)
        dynamics = self.plant.dynamics
        return dynamics.mass_matrix(q) @ ddrho - dynamics.coriolis_matrix(q, dq) @ drho + self.plant.gravity
