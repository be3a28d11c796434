"""Linear MPC by successive linearisation ([Samal2023]), with optional BMFLC tremor prediction.

Every ``relinearize_hz`` (100 Hz) the nominal plant is linearised about the measured state, spread over the
next control steps (``spread=True``, :class:`controllers.plant.Refresh`: the posture and loop closure in the
measuring step, the finite differences in the next, the QP's new model in the one after, so the model acts
4 ms after its state was measured and no step pays the whole relinearisation); every control step (500 Hz)
the QP below is updated in place and solved warm-started:

    min  Σ_{k=1..N} (x_k − r_k)ᵀ Q (x_k − r_k) + Σ_{k=0..N−1} (u_k − ū)ᵀ R (u_k − ū)  [+ slack penalty]
    s.t. x_{k+1} = A x_k + B u_k + w_k,  w_k = c + B_d d̂_k,   x_0 = measured state,
         u_min ≤ u_k ≤ u_max,   x_min ≤ x_k ≤ x_max softened,

N = 20, Q = P = diag(200, 1000, 0.1, 0.1), R = 0.4·I (the paper's values); x limits: the ROM and 270°/s.
ū is the action that holds the linearisation posture against gravity (our addition: with R on u itself, as in
the paper, the MPC trades a steady 0.013 rad sag for less holding torque). d̂ is zero for ``mpc`` and the
BMFLC prediction of the tremor torque over the horizon for ``mpc-bmflc`` (active suppression).

Backends (``backend=``):

* ``"daqp"`` (default): the condensed form in u alone (Γ, H rebuilt at relinearisation only), the state limits
  as DAQP soft constraints, warm-started from the shifted last plan. An active-set solve of 40 variables: exact,
  one or two iterations a step, whatever Q's scale. **Decision**: the default since the tuned suppress weights
  (q_scale) made OSQP's ADMM take 93 iterations on average and up to 590, so that ``mpc-bmflc`` on OSQP missed
  the 2 ms period (p99 1.7-2.0 ms, maximum 2.4 ms; ``studies.controller_timing``); on DAQP it stays inside the
  period on every id (docs/performance.md). It is also the exact solve of the QP stated: where the state limits
  bind (suppress, Eq. 33 beyond 270°/s) its first moves are within 1e-6 N·m of a tight polished OSQP solve, and
  OSQP's real-time setting is 0.027 N·m off (tested). The tuning cards of ``mpc`` and ``mpc-bmflc`` are tuned on
  DAQP.
* ``"osqp"``: sparse formulation z = (u_0..u_{N−1}, x_1..x_N, s_1..s_N) with slack s ≥ 0 on the
  state limits (exact penalty ρ₁ = 1e4, ρ₂ = 1e3: every QP is feasible). Set up once; afterwards only the
  A/B values in the constraint matrix (at relinearisation), the bounds and the linear cost change, written
  into preallocated arrays. eps 1e-3 without polishing (the real-time setting): polishing is one
  more factorisation per solve; closed loop it moved the tremor reduction by 0.1-0.17 dB and the Eq. 33 max
  error by < 1e-4 rad. ``polishing=True`` gives the first move of a 1e-10 solve to 6e-8 N·m (eps 1e-4
  without polishing was off by 4e-3 N·m).
"""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import daqp
import numpy as np
import scipy.sparse as sp

from wrist_gym import checks
from wrist_gym.physics import ROM_HIGH, ROM_LOW, VELOCITY_LIMIT

from .base import Controller
from .bmflc import TremorEstimator, make_bmflc
from .plant import NominalPlant, Refresh, holding_torque
from .qp import INFINITY, OSQPBackend
from .feedback import _every
from wrist_gym.filters import Butterworth2
from .suppress import VOLUNTARY_FREQUENCIES
from wrist_gym.wrist import Wrist

if TYPE_CHECKING:
    from collections.abc import Mapping
    from typing import Any

    import gymnasium
    import numpy.typing as npt

PAPER_Q = (200.0, 1000.0, 0.1, 0.1)
PAPER_R = (0.4, 0.4)
BACKENDS = ("osqp", "daqp")


class SparseOSQP:
    """The sparse QP on OSQP: z = (u_0..u_{N−1}, x_1..x_N, s_1..s_N), set up once, updated in place (module docstring).

    :param N: the horizon in control steps.
    :param Q: the state weights (4,).
    :param R: the input weights (2,).
    :param low: the action's lower bounds (2,).
    :param high: the action's upper bounds (2,).
    :param x_min: the soft lower state limits (4,).
    :param x_max: the soft upper state limits (4,).
    :param eps: OSQP's absolute and relative tolerance.
    :param polishing: whether OSQP polishes its solution.
    :param max_iter: OSQP's iteration limit.
    :param slack_linear: the linear penalty ρ₁ on the state-limit slack.
    :param slack_quadratic: the quadratic penalty ρ₂ on the state-limit slack.
    """

    def __init__(self, N: int, Q: npt.ArrayLike, R: npt.ArrayLike, low: npt.ArrayLike, high: npt.ArrayLike,
                 x_min: npt.ArrayLike, x_max: npt.ArrayLike, eps: float, polishing: bool, max_iter: int,
                 slack_linear: float, slack_quadratic: float) -> None:
        nu, nx = 2, 4
        self.N = N
        self.iu = lambda k: k * nu
        self.ix = lambda k: N * nu + k * nx
        self.isl = lambda k: N * nu + N * nx + k * nx
        nz = N * (nu + 2 * nx)
        P = sp.diags(np.concatenate([np.tile(2 * R, N), np.tile(2 * Q, N), np.full(N * nx, 2 * slack_quadratic)]),
                     format="csc")
        rows, cols, vals, a_entries, b_entries = [], [], [], [], []

        def add(r, c, v=1.0):
            rows.append(r), cols.append(c), vals.append(v)

        for k in range(N):          # dynamics: x_{k+1} − A x_k − B u_k = w_k (+ A x_0 for k = 0)
            for i in range(nx):
                add(k * nx + i, self.ix(k) + i)
                for j in range(nu):
                    add(k * nx + i, self.iu(k) + j, -1.0)
                    b_entries.append((k * nx + i, self.iu(k) + j, i, j))
                for j in range(nx if k > 0 else 0):
                    add(k * nx + i, self.ix(k - 1) + j, -1.0)
                    a_entries.append((k * nx + i, self.ix(k - 1) + j, i, j))
        r0 = N * nx
        for k in range(N):          # input bounds
            for j in range(nu):
                add(r0 + k * nu + j, self.iu(k) + j)
        r1 = r0 + N * nu
        for k in range(N):          # x + s ≥ x_min ; x − s ≤ x_max ; s ≥ 0
            for i in range(nx):
                add(r1 + k * nx + i, self.ix(k) + i), add(r1 + k * nx + i, self.isl(k) + i)
                add(r1 + (N + k) * nx + i, self.ix(k) + i), add(r1 + (N + k) * nx + i, self.isl(k) + i, -1.0)
                add(r1 + (2 * N + k) * nx + i, self.isl(k) + i)
        m = r1 + 3 * N * nx
        A = sp.csc_matrix((vals, (rows, cols)), shape=(m, nz))
        A.sort_indices()

        def position(r, c):
            start, end = A.indptr[c], A.indptr[c + 1]
            return start + int(np.searchsorted(A.indices[start:end], r))

        self.a_pos = np.array([position(r, c) for r, c, _, _ in a_entries])
        self.a_idx = np.array([(i, j) for _, _, i, j in a_entries])
        self.b_pos = np.array([position(r, c) for r, c, _, _ in b_entries])
        self.b_idx = np.array([(i, j) for _, _, i, j in b_entries])
        self.Ax = A.data.copy()
        self.l, self.u, self.q = np.zeros(m), np.zeros(m), np.zeros(nz)
        self.l[r0:r1], self.u[r0:r1] = np.tile(low, N), np.tile(high, N)
        self.l[r1:r1 + N * nx], self.u[r1:r1 + N * nx] = np.tile(x_min, N), INFINITY
        self.l[r1 + N * nx:r1 + 2 * N * nx], self.u[r1 + N * nx:r1 + 2 * N * nx] = -INFINITY, np.tile(x_max, N)
        self.l[r1 + 2 * N * nx:], self.u[r1 + 2 * N * nx:] = 0.0, INFINITY
        self.q[self.isl(0):] = slack_linear
        self.Q, self.R = Q, R
        self.qp = OSQPBackend(P, self.q, A, self.l, self.u, eps_abs=eps, eps_rel=eps, polishing=polishing,
                              warm_starting=True, verbose=False, max_iter=int(max_iter), check_termination=10)

    def set_model(self, A: np.ndarray, B: np.ndarray, u_hold: np.ndarray) -> None:
        """Write a new linearisation into the constraint matrix and ū into the linear cost.

        :param A: the (4, 4) state matrix.
        :param B: the (4, 2) input matrix.
        :param u_hold: ū, the action that holds the linearisation posture.
        """
        self.Ax[self.a_pos] = -A[self.a_idx[:, 0], self.a_idx[:, 1]]
        self.Ax[self.b_pos] = -B[self.b_idx[:, 0], self.b_idx[:, 1]]
        self.qp.update_matrix(self.Ax)
        self.A = A
        self.q[: self.ix(0)] = np.tile(-2.0 * self.R * u_hold, self.N)

    def solve(self, x0: npt.ArrayLike, w: npt.ArrayLike, reference: npt.ArrayLike) -> tuple[np.ndarray, int, bool]:
        """Solve the QP from ``x0``, warm-started.

        :param x0: the measured state (4,).
        :param w: the (N, 4) affine terms w_k.
        :param reference: the (N, 4) targets for x_1..x_N.
        :returns: (the first move u_0, OSQP's iterations, whether it solved).
        """
        N = self.N
        rhs = self.l[: N * 4].reshape(N, 4)
        rhs[:] = w
        rhs[0] += self.A @ x0
        self.u[: N * 4] = self.l[: N * 4]
        self.q[self.ix(0):self.isl(0)] = (-2.0 * self.Q * reference).ravel()
        self.qp.update_vectors(self.q, self.l, self.u)
        x, iterations, ok = self.qp.solve()
        return x[:2], iterations, ok


class CondensedDAQP:
    """The condensed QP in U = (u_0..u_{N−1}) on DAQP; state limits as soft constraints.

    :param N: the horizon in control steps.
    :param Q: the state weights (4,).
    :param R: the input weights (2,).
    :param low: the action's lower bounds (2,).
    :param high: the action's upper bounds (2,).
    :param x_min: the soft lower state limits (4,).
    :param x_max: the soft upper state limits (4,).
    """

    def __init__(self, N: int, Q: npt.ArrayLike, R: npt.ArrayLike, low: npt.ArrayLike, high: npt.ArrayLike,
                 x_min: npt.ArrayLike, x_max: npt.ArrayLike, **_: Any) -> None:
        self.N, self.Q, self.R = N, Q, R
        self.Qbar = np.tile(Q, N)
        self.Rbar = np.tile(R, N)
        self.bounds_low, self.bounds_high = np.tile(low, N), np.tile(high, N)
        self.x_min, self.x_max = np.tile(x_min, N), np.tile(x_max, N)
        self.sense = np.concatenate([np.zeros(2 * N, dtype=np.int32), np.full(4 * N, 8, dtype=np.int32)])
        self.previous = np.zeros(2 * N)
        k, j = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
        self._lag = np.clip(k - j, 0, N - 1)
        self._causal = (j <= k)[:, :, None, None].astype(float)

    def set_model(self, A: np.ndarray, B: np.ndarray, u_hold: np.ndarray) -> None:
        """Rebuild the condensed matrices (Φ, Ψ, Γ, H) for a new linearisation.

        :param A: the (4, 4) state matrix.
        :param B: the (4, 2) input matrix.
        :param u_hold: ū, the action that holds the linearisation posture.
        """
        N = self.N
        powers = np.empty((N + 1, 4, 4))
        powers[0] = np.eye(4)
        for k in range(N):
            powers[k + 1] = A @ powers[k]
        self.Phi = powers[1:].reshape(4 * N, 4)                               # x_{k+1} = A^{k+1} x_0 + ...
        lag = self._lag                                                        # k − j for block (k, j)
        self.Psi = (powers[lag] * self._causal).transpose(0, 2, 1, 3).reshape(4 * N, 4 * N)
        self.Gamma = ((powers[:N] @ B)[lag] * self._causal).transpose(0, 2, 1, 3).reshape(4 * N, 2 * N)
        qg = self.Qbar[:, None] * self.Gamma
        self.H = 2.0 * (self.Gamma.T @ qg + np.diag(self.Rbar))
        self.GQ = 2.0 * qg.T                                     # (2N, 4N)
        self.f_hold = -2.0 * self.Rbar * np.tile(u_hold, N)

    def solve(self, x0: npt.ArrayLike, w: npt.ArrayLike, reference: npt.ArrayLike) -> tuple[np.ndarray, int, bool]:
        """Solve the QP from ``x0``, warm-started from the shifted last plan.

        :param x0: the measured state (4,).
        :param w: the (N, 4) affine terms w_k.
        :param reference: the (N, 4) targets for x_1..x_N.
        :returns: (the first move u_0, DAQP's iterations, whether it solved).
        """
        free = self.Phi @ x0 + self.Psi @ w.ravel()
        f = self.GQ @ (free - reference.ravel()) + self.f_hold
        upper = np.concatenate([self.bounds_high, self.x_max - free])
        lower = np.concatenate([self.bounds_low, self.x_min - free])
        start = np.concatenate([self.previous[2:], self.previous[-2:]])
        x, _, exitflag, info = daqp.solve(self.H, f, self.Gamma, upper, lower, self.sense, primal_start=start)
        ok = exitflag >= 1
        if ok:
            self.previous = x
        return x[:2], int(info["iterations"]), ok


class MPCController(Controller):
    """Linear MPC by successive linearisation (``mpc``, ``mpc-bmflc``): see the module docstring.

    In the suppress task (``mpc-bmflc`` only) the reference over the horizon is the voluntary motion estimated by a
    causal low-pass of the sensed state (``cutoff_hz``), extrapolated at its velocity, and the BMFLC (with slow
    components) predicts the person's whole muscle torque; ū is the exoskeleton's own weight (zero on Wrist-v1): the
    person holds their own hand.

    :param env: the wrist-gym env.
    :param horizon: N, in control steps.
    :param Q: the state weights (4,), the paper's by default.
    :param R: the input weights (2,), the paper's by default.
    :param relinearize_hz: the relinearisation rate.
    :param backend: the QP solver, ``"daqp"`` (default) or ``"osqp"``.
    :param eps: OSQP's tolerance (DAQP's active-set solve is exact).
    :param polishing: whether OSQP polishes its solution.
    :param max_iter: OSQP's iteration limit.
    :param slack_linear: the linear penalty ρ₁ on the state-limit slack.
    :param slack_quadratic: the quadratic penalty ρ₂ on the state-limit slack.
    :param hold_input: whether ū is the holding torque (assist); False: ū = 0, as in the paper.
    :param velocity_limit: the soft velocity limit, rad/s.
    :param bmflc: a BMFLC preset (:func:`~wrist_gym.controllers.bmflc.make_bmflc`) to predict the tremor torque d̂
        (``mpc-bmflc``); None: d̂ = 0 (``mpc``).
    :param bmflc_kwargs: overrides of the BMFLC preset.
    :param model_params: keyword arguments of :class:`wrist_gym.Wrist` that override the env's plant (a mismatched
        model).
    :param linearization: the :class:`~wrist_gym.controllers.plant.NominalPlant` method, ``"tangent"`` or ``"mjd"``.
    :param cutoff_hz: suppress: the low-pass cutoff of the voluntary-motion estimate.
    :param q_scale: a factor on Q (the tracking against the effort R).
    :param spread: whether a relinearisation is spread over control steps
        (:class:`~wrist_gym.controllers.plant.Refresh`).
    :raises ValueError: for a suppress env without ``bmflc``, an unknown ``backend`` or an out-of-range setting.
    """

    name = "mpc"
    #: the main gain: the scale of the state cost Q against the input cost R (suppress: below the paper's 1;
    #: assist: either side of it)
    tunable = {"q_scale": (1e-3, 100.0, "× Q")}
    tasks = ("assist", "suppress")

    def __init__(self, env: gymnasium.Env, horizon: int = 20, Q: npt.ArrayLike = PAPER_Q, R: npt.ArrayLike = PAPER_R,
                 relinearize_hz: float = 100.0, backend: str = "daqp", eps: float = 1e-3, polishing: bool = False,
                 max_iter: int = 4000, slack_linear: float = 1e4, slack_quadratic: float = 1e3, hold_input: bool = True,
                 velocity_limit: float = VELOCITY_LIMIT, bmflc: str | None = None,
                 bmflc_kwargs: Mapping[str, Any] | None = None, model_params: dict[str, Any] | None = None,
                 linearization: str = "tangent", cutoff_hz: float = 1.5, q_scale: float = 1.0,
                 spread: bool = True) -> None:
        super().__init__(env)
        self.suppress = self.task == "suppress"
        if self.suppress and bmflc is None:
            raise ValueError("the MPC needs the voluntary reference in the assist task; in 'suppress' use "
                             "'mpc-bmflc' (the intent estimated from the sensed motion)")
        if backend not in BACKENDS:
            raise ValueError(f"unknown QP backend {backend!r}; valid: {', '.join(BACKENDS)}")
        self.N = checks.integer("horizon", horizon, low=1)
        self.Q = checks.array("Q", Q, (4,), low=0.0)
        self.R = checks.array("R", R, (2,), low=0.0)
        for name, value in (("eps", eps), ("velocity_limit", velocity_limit)):
            checks.number(name, value, low=0.0, low_open=True)
        for name, value in (("slack_linear", slack_linear), ("slack_quadratic", slack_quadratic)):
            checks.number(name, value, low=0.0)
        checks.integer("max_iter", max_iter, low=1)
        self.plant = NominalPlant(self.env, model_params, method=linearization)
        self.relinearize_every = _every(relinearize_hz, self.dt)
        bmflc_options = dict(bmflc_kwargs or {})
        if self.suppress:

            bmflc_options.setdefault("voluntary_frequencies", VOLUNTARY_FREQUENCIES)
            self.filter = Butterworth2(cutoff_hz, 1.0 / self.dt, "lowpass", channels=4, start="steady",
                                       name="cutoff_hz")
            kwargs = dict(self.env.plant_kwargs, **(model_params or {}))
            self._bare = Wrist(exo=None, timestep=self.dt, integrator="implicitfast", **kwargs) if env.unwrapped.exo else None
        self.Q = self.Q * checks.number("q_scale", q_scale, low=0.0, low_open=True)
        self.estimator = None if bmflc is None else TremorEstimator(self.plant, make_bmflc(bmflc, **bmflc_options))
        self.name = "mpc-bmflc" if bmflc else "mpc"
        self.hold_input = bool(hold_input)
        x_min = np.concatenate([ROM_LOW, [-velocity_limit] * 2])
        x_max = np.concatenate([ROM_HIGH, [velocity_limit] * 2])
        formulation = SparseOSQP if backend == "osqp" else CondensedDAQP
        # the QP as a fresh controller has it: reset() builds it again once it has solved (OSQP keeps its warm
        # start and adapted rho across solves, DAQP its primal start), so an episode after reset() repeats a
        # fresh controller's to the bit
        self._new_qp = functools.partial(formulation, self.N, self.Q, self.R, self.low, self.high, x_min, x_max,
                                         eps=eps, polishing=polishing, max_iter=max_iter, slack_linear=slack_linear,
                                         slack_quadratic=slack_quadratic)
        self.qp = self._new_qp()
        self._qp_used = False
        self.backend = backend
        self._w = np.zeros((self.N, 4))
        self._reference = np.zeros((self.N, 4))
        bare = getattr(self, "_bare", None)
        self.refresh = Refresh(self.plant, self.relinearize_every, "linear", on_commit=self._install,
                               extra=(lambda state: holding_torque(bare, state[:2])) if bare is not None else None,
                               spread=spread)
        self._future = np.arange(self.N) * self.dt

    def _install(self, bare_holding):
        """A new linearisation is in the plant: the QP's model and ū (one control step, after the phases)."""
        plant = self.plant
        if not self.suppress:
            hold = np.clip(plant.to_action(plant.gravity), self.low, self.high) if self.hold_input else np.zeros(2)
        elif bare_holding is None:
            hold = np.zeros(2)
        else:
            hold = np.clip(plant.to_action(plant.gravity - bare_holding), self.low, self.high)
        self.qp.set_model(plant.A, plant.B, hold)

    def _reset(self):
        self._steps = 0
        if self._qp_used:
            self.qp, self._qp_used = self._new_qp(), False
        self.refresh.reset()
        self._last_action = np.zeros(2)
        if self.suppress:
            self.filter.reset()
        self.iterations = []
        self.failures = 0
        if self.estimator is not None:
            self.estimator.reset()

    def _act(self, obs, info):
        if self.suppress:
            return self._act_suppress(obs, info)
        state = obs[:4]
        plant = self.plant
        self.refresh(self.step_index, state, self._last_action)
        self._w[:] = plant.c
        if self.estimator is not None:
            self.estimator.observe(self.time, state)
            self._w += self.estimator.predict(self.time + self._future) @ plant.B_d.T
        rho, drho, _ = self.env.reference.evaluate(self.time + self.dt * (1 + self._future / self.dt))
        self._reference[:, :2], self._reference[:, 2:] = rho, drho
        return self._solve(state)

    def _act_suppress(self, obs, info):
        state = obs[:4]
        plant = self.plant
        now = self._now(info)
        self.refresh(self._steps, state, self._last_action)
        voluntary = self.filter.step(state)
        self.estimator.observe(now, state)
        self._w[:] = plant.c
        self._w += self.estimator.predict(now + self._future, "all") @ plant.B_d.T
        ahead = (self._future + self.dt)[:, None]
        self._reference[:, :2] = voluntary[:2] + voluntary[2:] * ahead
        self._reference[:, 2:] = voluntary[2:]
        return self._solve(state)

    def _solve(self, state):
        """Solve the QP for the prepared disturbance and reference; on failure hold the last action."""
        self._qp_used = True
        first, iterations, ok = self.qp.solve(state, self._w, self._reference)
        self.iterations.append(iterations)
        if ok and np.all(np.isfinite(first)):
            action = first.copy()
        else:
            self.failures += 1
            action = self._last_action
        if self.estimator is not None:
            self.estimator.remember(state, action)
        self._last_action = action
        self._steps += 1
        return action

    def _extra_stats(self):
        it = np.asarray(self.iterations)
        return {"backend": self.backend, "qp_iterations_mean": float(it.mean()) if it.size else 0.0,
                "qp_iterations_max": int(it.max()) if it.size else 0, "qp_failures": int(self.failures)}
