"""``WristGym/TAWE-v0``: the wrist of ``Wrist-v0`` inside the TAWE exoskeleton, driven by its motors J1, J2.

Same kwargs, observation, reward and episode end as :mod:`wrist_gym.envs.wrist_v0`; the tremor still acts on
the wrist (muscle torques on FE, RUD).

## Action space

``Box(low, high, (2,), float64)``: motor torques at TAWE joints J1 (about the RUD axis) and J2 (about the
FE axis), N·m. The limits are derived from the wrist torque limits through the input Jacobian at neutral:
the motor torques that reproduce the four corners of the wrist-torque box, u = J_u⁻ᵀ τ, and the box around
them (so that every wrist torque inside the MPC paper's limits is reachable at neutral). Clipping, NaN and
shape errors as in Wrist-v0.

| Num | Action            | Unit |
|-----|-------------------|------|
| 0   | J1 motor torque   | N·m  |
| 1   | J2 motor torque   | N·m  |

## Info

Everything of Wrist-v0 (``applied_torque`` is the motor torque), plus ``wrist_torque_equivalent``: the
generalized torque J_uᵀ u on (FE, RUD) that the motors exert, with J_u = ∂(θ_J1, θ_J2)/∂(q1, q2) at the
state where the torque was applied.
"""
from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

from ..wrist import Wrist
from .wrist_v0 import WristEnv, torque_box

if TYPE_CHECKING:
    from typing import Any


class TaweEnv(WristEnv):
    exo = "tawe"

    def _make_plant(self, **kwargs):
        return Wrist(exo="tawe", **kwargs)

    def _action_bounds(self, torque_limits):
        low, high = torque_box(torque_limits)
        self.wrist.set_angles(0.0, 0.0)
        jacobian = self.wrist.input_jacobian()
        corners = np.array(list(itertools.product(*zip(low, high))))        # (4, 2) wrist torques
        motor = np.linalg.solve(jacobian.T, corners.T).T                   # u = J_u^{-T} τ
        self.neutral_input_jacobian = jacobian
        return motor.min(axis=0), motor.max(axis=0)

    def _apply_action(self, applied):
        self._input_jacobian = self.wrist.input_jacobian()
        self.wrist.apply_exo_torque(applied[0], applied[1])

    def _wrist_torque(self):
        if self._device_models:
            return self._device_torque
        jacobian = getattr(self, "_input_jacobian", None)
        return self._applied if jacobian is None else jacobian.T @ self._applied

    def _deliver(self, command):
        """Motor torques through the actuator; with a cuff, its torque on the hand (in wrist coordinates) is
        produced by the motors through J_u⁻ᵀ (the exo's links stay on the hand side of the spring)."""
        self._input_jacobian = jacobian = self.wrist.input_jacobian()
        delivered = self.actuator(command)
        self._delivered[:] = delivered
        if self.cuff.ideal:
            self._device_torque[:] = jacobian.T @ delivered
            motor = delivered
        else:
            self._device_torque[:] = self.cuff(jacobian.T @ delivered, self._state)
            motor = np.linalg.solve(jacobian.T, self._device_torque)
        self.wrist.apply_exo_torque(float(motor[0]), float(motor[1]))

    def _info(self, terms, unstable):
        info = super()._info(terms, unstable)
        jacobian = getattr(self, "_input_jacobian", None)
        info["wrist_torque_equivalent"] = (np.zeros(2) if jacobian is None or self._step_index == 0
                                           else (jacobian.T @ info["applied_torque"] if not self._device_models
                                                 else self._device_torque.copy()))
        return info

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        self._input_jacobian = None
        return super().reset(seed=seed, options=options)
