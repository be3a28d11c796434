"""A minimal wrist-gym controller: the template for putting your own method into ``wrist-gym bench``.

    wrist-gym bench --suite suppress-smoke --controllers examples.my_controller:ViscousBrake --plugin-path .
    # or, in your own code:  wrist_gym.controllers.register("brake", ViscousBrake)
    # or, in your package's pyproject.toml:
    #   [project.entry-points."wrist_gym.controllers"]
    #   brake = "my_pkg.my_controller:ViscousBrake"

A controller subclasses :class:`wrist_gym.controllers.base.Controller` and implements ``_act``:

* ``__init__(env, **kwargs)``: call ``super().__init__(env)`` first. It checks the env, and sets ``self.env``
  (in the suppress task a ``DeviceView``: the plant's kwargs, the exo, the control period and the spaces, never
  the person's intent or tremor), ``self.low`` / ``self.high`` (the action box, N·m) and ``self.dt`` (s).
* ``tasks``: the tasks it can run. ``"suppress"``: the observation is the device's encoders (q1, q2, q̇1, q̇2:
  rad, rad/s) and ``info`` is :func:`wrist_gym.tasks.device_info` (time, applied torque); ``"assist"``: the
  observation adds the reference (ρ1, ρ2, ρ̇1, ρ̇2) and ``info`` is the env's.
* ``_reset()``: clear the episode state (called by ``reset(seed)``, and when the env's time goes back).
* ``_act(obs, info) -> action``: torques on (FE, RUD) in N·m (J1, J2 on TAWE); ``act`` clips them to the box and
  times each call (``stats()``: compute time per step).
"""
import numpy as np

from wrist_gym.controllers.base import Controller


class ViscousBrake(Controller):
    """u = −B q̇ on both axes: a damper that resists fast (tremor) motion more than slow (voluntary) motion."""

    name = "viscous-brake"
    tasks = ("assist", "suppress")

    def __init__(self, env, damping: float = 0.3):
        super().__init__(env)
        self.damping = float(damping)            # N·m·s/rad

    def _reset(self):
        pass                                     # no episode state

    def _act(self, obs, info):
        velocity = obs[2:4]                      # q̇1, q̇2 in both tasks
        return -self.damping * np.asarray(velocity)
