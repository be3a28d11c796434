"""Linear MPC by successive linearisation on OSQP (Samal & Barry 2023), with optional BMFLC tremor prediction.

Every ``relinearize_hz`` (100 Hz) the nominal plant is linearised about the measured state; every control step
(500 Hz) the QP below is updated in place and solved warm-started:

    min  Σ_{k=1..N} (x_k − r_k)ᵀ Q (x_k − r_k) + Σ_{k=0..N−1} (u_k − ū)ᵀ R (u_k − ū) + Σ_k (ρ₁ 1ᵀ s_k + ρ₂ s_kᵀ s_k)
    s.t. x_{k+1} = A x_k + B u_k + c + B_d d̂_k,   x_0 = measured state,
         u_min ≤ u_k ≤ u_max,   x_min − s_k ≤ x_k ≤ x_max + s_k,   s_k ≥ 0,

N = 20, Q = P = diag(200, 1000, 0.1, 0.1), R = 0.4·I (the paper's values), x limits the ROM and 270°/s; ū is
the action that holds the linearisation posture against gravity (our addition: with R on u itself, as in the
paper, the MPC trades a steady 0.013 rad sag for less holding torque); the
slack s makes every QP feasible (exact penalty ρ₁ = 1e4, ρ₂ = 1e3). d̂ is zero for ``mpc`` and the BMFLC
prediction of the tremor torque over the horizon for ``mpc-bmflc`` (active suppression).

Sparse formulation, z = (u_0..u_{N−1}, x_1..x_N, s_1..s_N). OSQP is set up once; afterwards only the values of
A and B in the constraint matrix (``update(Ax=...)``, at relinearisation), the bounds (``l``, ``u``) and the
linear cost (``q``) change, all written into preallocated arrays.
"""
from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from wrist_gym.envs.wrist_v0 import ROM_HIGH, ROM_LOW, VELOCITY_LIMIT

from .base import Controller
from .bmflc import TremorEstimator, make_bmflc
from .plant import NominalPlant

PAPER_Q = (200.0, 1000.0, 0.1, 0.1)
PAPER_R = (0.4, 0.4)


class MPCController(Controller):
    name = "mpc"

    def __init__(self, env, horizon=20, Q=PAPER_Q, R=PAPER_R, relinearize_hz=100.0, eps=1e-5,
                 slack_linear=1e4, slack_quadratic=1e3, bmflc=None, bmflc_kwargs=None, model_params=None,
                 max_iter=4000, polishing=True, hold_input=True):
        super().__init__(env)
        self.N = int(horizon)
        self.Q = np.asarray(Q, float)
        self.R = np.asarray(R, float)
        if self.N < 1 or self.Q.shape != (4,) or self.R.shape != (2,):
            raise ValueError("horizon >= 1, Q: 4 weights (q1, q2, q̇1, q̇2), R: 2 weights")
        self.plant = NominalPlant(env, model_params)
        self.relinearize_every = max(1, int(round(1.0 / (relinearize_hz * self.dt))))
        self.estimator = None if bmflc is None else TremorEstimator(self.plant, make_bmflc(bmflc, **(bmflc_kwargs or {})))
        self.name = "mpc-bmflc" if bmflc else "mpc"
        self.x_min = np.concatenate([ROM_LOW, [-VELOCITY_LIMIT] * 2])
        self.x_max = np.concatenate([ROM_HIGH, [VELOCITY_LIMIT] * 2])
        self.settings = dict(eps_abs=eps, eps_rel=eps, polishing=polishing, warm_starting=True, verbose=False,
                             max_iter=int(max_iter), check_termination=10)
        self.slack_linear, self.slack_quadratic = float(slack_linear), float(slack_quadratic)
        self.hold_input = bool(hold_input)
        self._build()

    # --- QP structure, built once -------------------------------------------------------------------------
    def _build(self):
        N = self.N
        nu, nx = 2, 4
        self._iu = lambda k: k * nu                      # offsets of u_k, x_{k+1}, s_{k+1} in z
        self._ix = lambda k: N * nu + k * nx
        self._is = lambda k: N * nu + N * nx + k * nx
        nz = N * (nu + 2 * nx)
        diag = np.concatenate([np.tile(2 * self.R, N), np.tile(2 * self.Q, N), np.full(N * nx, 2 * self.slack_quadratic)])
        P = sp.diags(diag, format="csc")
        rows, cols, vals = [], [], []
        self._a_entries, self._b_entries = [], []        # (k, i, j) of −A and −B blocks, in insertion order

        def add(r, c, v):
            rows.append(r), cols.append(c), vals.append(v)

        # dynamics: x_{k+1} − A x_k − B u_k = c + B_d d_k (x_0 term moved to the bounds)
        for k in range(N):
            for i in range(nx):
                add(k * nx + i, self._ix(k) + i, 1.0)
                for j in range(nu):
                    add(k * nx + i, self._iu(k) + j, -1.0)
                    self._b_entries.append((k * nx + i, self._iu(k) + j, i, j))
                if k > 0:
                    for j in range(nx):
                        add(k * nx + i, self._ix(k - 1) + j, -1.0)
                        self._a_entries.append((k * nx + i, self._ix(k - 1) + j, i, j))
        r0 = N * nx
        for k in range(N):                                  # input bounds
            for j in range(nu):
                add(r0 + k * nu + j, self._iu(k) + j, 1.0)
        r1 = r0 + N * nu
        for k in range(N):                                  # x_k + s_k ≥ x_min ; x_k − s_k ≤ x_max ; s_k ≥ 0
            for i in range(nx):
                add(r1 + k * nx + i, self._ix(k) + i, 1.0), add(r1 + k * nx + i, self._is(k) + i, 1.0)
                add(r1 + N * nx + k * nx + i, self._ix(k) + i, 1.0)
                add(r1 + N * nx + k * nx + i, self._is(k) + i, -1.0)
                add(r1 + 2 * N * nx + k * nx + i, self._is(k) + i, 1.0)
        m = r1 + 3 * N * nx
        A = sp.csc_matrix((vals, (rows, cols)), shape=(m, nz))
        A.sort_indices()
        # positions of the −A, −B values in A.data (CSC), to update them in place
        def position(r, c):
            start, end = A.indptr[c], A.indptr[c + 1]
            return start + int(np.searchsorted(A.indices[start:end], r))
        self._a_pos = np.array([position(r, c) for r, c, _, _ in self._a_entries], dtype=np.int64)
        self._a_idx = np.array([(i, j) for _, _, i, j in self._a_entries], dtype=np.int64)
        self._b_pos = np.array([position(r, c) for r, c, _, _ in self._b_entries], dtype=np.int64)
        self._b_idx = np.array([(i, j) for _, _, i, j in self._b_entries], dtype=np.int64)
        self._Ax = A.data.copy()
        self._l = np.zeros(m)
        self._u = np.zeros(m)
        self._q = np.zeros(nz)
        self._l[r0:r1] = np.tile(self.low, N)
        self._u[r0:r1] = np.tile(self.high, N)
        self._l[r1:r1 + N * nx] = np.tile(self.x_min, N)
        self._u[r1:r1 + N * nx] = np.inf
        self._l[r1 + N * nx:r1 + 2 * N * nx] = -np.inf
        self._u[r1 + N * nx:r1 + 2 * N * nx] = np.tile(self.x_max, N)
        self._l[r1 + 2 * N * nx:] = 0.0
        self._u[r1 + 2 * N * nx:] = np.inf
        self._q[self._is(0):] = self.slack_linear
        self._rows = (r0, r1, m)
        self._dyn_rhs = np.zeros(N * nx)
        self._reference = np.zeros((N, nx))
        self._disturbance = np.zeros((N, 2))
        self._future = np.arange(N) * self.dt
        self.solver = osqp.OSQP()
        self.solver.setup(P=P, q=self._q, A=A, l=self._l, u=self._u, **self.settings)
        self._P = P

    # --- per step -----------------------------------------------------------------------------------------
    def _reset(self):
        self._steps = 0
        self._last_action = np.zeros(2)
        self.iterations = []
        self.infeasible = 0
        if self.estimator is not None:
            self.estimator.reset()

    def _write_model(self):
        plant = self.plant
        self._Ax[self._a_pos] = -plant.A[self._a_idx[:, 0], self._a_idx[:, 1]]
        self._Ax[self._b_pos] = -plant.B[self._b_idx[:, 0], self._b_idx[:, 1]]
        self.solver.update(Ax=self._Ax)
        hold = np.clip(plant.to_action(plant.gravity), self.low, self.high) if self.hold_input else np.zeros(2)
        self._q[: self._ix(0)] = np.tile(-2.0 * self.R * hold, self.N)

    def _act(self, obs, info):
        state = obs[:4]
        if self._steps % self.relinearize_every == 0:
            self.plant.linearize(state, self._last_action)
            self._write_model()
        if self.estimator is not None:
            self.estimator.observe(self.time, state)
            self._disturbance[:] = self.estimator.predict(self.time + self._future)
        plant, N = self.plant, self.N
        # dynamics right-hand sides: c + B_d d_k, plus A x_0 on the first block
        rhs = self._dyn_rhs.reshape(N, 4)
        rhs[:] = plant.c
        if self.estimator is not None:
            rhs += self._disturbance @ plant.B_d.T
        rhs[0] += plant.A @ state
        self._l[:N * 4] = self._dyn_rhs
        self._u[:N * 4] = self._dyn_rhs
        # tracking cost: −2 Q r_k on x_{k+1}
        rho, drho, _ = self.env.reference.evaluate(self.time + self.dt * (1 + np.arange(N)))
        self._reference[:, :2], self._reference[:, 2:] = rho, drho
        self._q[self._ix(0):self._is(0)] = (-2.0 * self.Q * self._reference).ravel()
        self.solver.update(q=self._q, l=self._l, u=self._u)
        result = self.solver.solve(raise_error=False)
        self.iterations.append(result.info.iter)
        if result.x is None or not np.all(np.isfinite(result.x[:2])):
            self.infeasible += 1
            action = self._last_action
        else:
            action = result.x[:2].copy()
        if self.estimator is not None:
            self.estimator.remember(state, action)
        self._last_action = action
        self._steps += 1
        return action

    def _extra_stats(self):
        it = np.asarray(self.iterations)
        return {"qp_iterations_mean": float(it.mean()) if it.size else 0.0,
                "qp_iterations_max": int(it.max()) if it.size else 0, "qp_failures": int(self.infeasible)}
