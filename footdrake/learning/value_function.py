"""The value function V(s) = theta^T phi(s) (eq. 5) learned by the QP of eq. 7 (Lee et al. [2]).

Eq. 7, as solved here (i indexes demonstrations, j the sub-optimal actions kept for i):

    max_{theta, b, delta}  delta - beta * sum_i (V(s_i) - R(s_i, a*_i) - gamma V(F(s_i, a*_i)))^2
                           - alpha * ||theta||^2
    s.t.  R(s_i, a*_i) + gamma V(F(s_i, a*_i)) - R(s_i, a_ij) - gamma V(F(s_i, a_ij)) >= delta
          for every i and j,

with V(s) = theta . phi~(s) + b.  Writing u_i = phi~(s_i) - gamma phi~(F(s_i, a*_i)),
g_ij = gamma (phi~(F(s_i, a*_i)) - phi~(F(s_i, a_ij))) and r_ij = R(s_i, a*_i) - R(s_i, a_ij),
it is the convex QP

    min  -delta + beta ||U theta + (1 - gamma) b 1 - R*||^2 + alpha ||theta||^2
    s.t. g_ij . theta - delta >= -r_ij,

built with pydrake's MathematicalProgram (one AddQuadraticCost, one AddLinearConstraint
holding every row) and solved by Clarabel (or OSQP at 1e-6 tolerances).  It is always
feasible (delta is free) and bounded as soon as there is one margin constraint (alpha > 0).
A failed solve raises QPSolveError naming the solver and its status; there is no silent
fallback.

**The intercept b.**  The features (features.LINEAR_FEATURE_NAMES) carry no constant: in the
margin constraints and in eq. 4 a constant cancels.  The Bellman residual does not cancel
it: V(s) - gamma V(s') contains (1 - gamma) b.  Steady progress earns about the same reward
every step, so the expert's discounted return is nearly a constant; without b the
residual term would bend theta to imitate that constant with the goal-distance features.
So the estimator fits b, unpenalised (``fit_intercept=True``, sklearn's convention); it
changes no decision.

**Standardisation.**  phi~ = (phi - mean_) / scale_ with mean_ the mean of every phi in the
QP and scale_ the RMS of phi(F(s_i, a*_i)) - phi(F(s_i, a_ij)), the spread *between the
successors of one state* (the only spread the margins see; the goal distance varies by
metres across demonstrations but by centimetres across one state's candidates, so the
overall spread would make the margins insensitive to theta and let alpha dominate).
Features that never differ within a state fall back to their overall spread, then to 1.
theta_ lives in the standardised space: V(s) = theta_ . (phi(s) - mean_) / scale_ + intercept_.

**Why fit is structured.**  The data of eq. 7 are not rows with one target each: every
demonstration contributes a state, the expert's successor and J alternatives with their
rewards.  A flat (X, y) encoding would either hide this structure in column conventions
that random test data cannot satisfy, or reduce the problem to something else (without
constraints eq. 7 is unbounded), so scikit-learn's generic ``check_estimator`` does not
apply.  The estimator follows the rest of the contract (parameters stored by ``__init__``,
``get_params``/``set_params``/``clone``, ``fit`` returns self, learned attributes end with
``_``, NotFittedError before fit), which tests/test_value_function.py checks.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

SOLVERS = ("clarabel", "osqp")


class QPSolveError(RuntimeError):
    """The eq. 7 QP was not solved; the message names the solver and its status."""


class Eq7ValueFunction(BaseEstimator):
    """Linear value function learned by eq. 7.

    Parameters:
      alpha: weight of ||theta||^2 (regularisation), > 0.
      beta: weight of the squared Bellman residuals of the expert's actions, >= 0.
      gamma: discount factor in [0, 1).
      solver: "clarabel" or "osqp" (eps_abs = eps_rel = 1e-6).
      standardize: standardise the features (see the module docstring).
      fit_intercept: give V an unpenalised constant b (see the module docstring).
      max_iter: solver iteration limit (None: the solver's default).

    Learned attributes:
      theta_: (k,) weights on standardised features.
      intercept_: the constant b of V (0 when fit_intercept=False).
      delta_: the margin delta at the optimum.
      mean_, scale_: (k,) the standardisation (0 and 1 when standardize=False).
      objective_: value of the maximised objective of eq. 7.
      solve_time_s_: wall time of the solver's Solve() call [s].
      n_constraints_: number of margin constraints; n_variables_: k + 2 (theta, b, delta),
        k + 1 without intercept.
      solver_name_: the solver that solved it.
      n_features_in_: k.
    """

    def __init__(self, alpha: float = 1e-3, beta: float = 1e-2, gamma: float = 0.9,
                 solver: str = "clarabel", standardize: bool = True, fit_intercept: bool = True,
                 max_iter: int | None = None):
        self.alpha = alpha
        self.beta = beta
        self.gamma = gamma
        self.solver = solver
        self.standardize = standardize
        self.fit_intercept = fit_intercept
        self.max_iter = max_iter

    def fit(self, phi_s, r_star, phi_next_star, r_sub, phi_next_sub, sub_mask=None):
        """Solves eq. 7.

        Args:
          phi_s: (m, k) phi(s_i) of the m demonstrated states.
          r_star: (m,) R(s_i, a*_i) of the expert's actions.
          phi_next_star: (m, k) phi(F(s_i, a*_i)).
          r_sub: (m, J) R(s_i, a_ij) of J sub-optimal actions per demonstration.
          phi_next_sub: (m, J, k) phi(F(s_i, a_ij)).
          sub_mask: (m, J) bool, which sub-optimal slots are used (demonstrations with
            fewer than J alternatives); default all.

        Returns self.  Raises ValueError on inconsistent shapes, non-finite data, bad
        parameters or no margin constraint; QPSolveError when the solver fails.
        """
        self._check_params()
        phi_s = _as_2d(phi_s, "phi_s")
        m, k = phi_s.shape
        r_star = _as_nd(r_star, "r_star", (m,))
        phi_next_star = _as_nd(phi_next_star, "phi_next_star", (m, k))
        r_sub = np.asarray(r_sub, float)
        if r_sub.ndim != 2 or r_sub.shape[0] != m:
            raise ValueError(f"r_sub must have shape (m={m}, J), got {r_sub.shape}")
        J = r_sub.shape[1]
        phi_next_sub = _as_nd(phi_next_sub, "phi_next_sub", (m, J, k))
        mask = (np.ones((m, J), bool) if sub_mask is None
                else np.asarray(sub_mask, bool))
        if mask.shape != (m, J):
            raise ValueError(f"sub_mask must have shape {(m, J)}, got {mask.shape}")
        # Unused slots may hold anything (e.g. NaN padding); used ones must be finite.
        if not (np.isfinite(r_sub[mask]).all() and np.isfinite(phi_next_sub[mask]).all()):
            raise ValueError("r_sub / phi_next_sub contain non-finite values in used slots")
        n_con = int(mask.sum())
        if n_con == 0:
            raise ValueError("eq. 7 needs at least one sub-optimal action (margin constraint); "
                             "without one delta is unbounded")
        self.n_features_in_ = k

        if self.standardize:
            allphi = np.concatenate([phi_s, phi_next_star, phi_next_sub[mask]])
            mean = allphi.mean(0)
            # The scale is the spread *between the successors of one state* (RMS of
            # phi(s'*) - phi(s'_ij)): the margins only see these differences, which are far
            # smaller than the spread across states (the goal distance varies by metres
            # across demonstrations, by centimetres across one state's candidates).
            # Features that never differ within a state fall back to their overall spread.
            diff = phi_next_star[:, None, :] - phi_next_sub
            within = np.sqrt((diff[mask] ** 2).mean(0))
            overall = allphi.std(0)
            tiny = 1e-12 * np.maximum(1.0, np.abs(mean))
            scale = np.where(within > tiny, within, np.where(overall > tiny, overall, 1.0))
        else:
            mean, scale = np.zeros(k), np.ones(k)
        z = lambda a: (a - mean) / scale  # noqa: E731
        g = self.gamma
        U = z(phi_s) - g * z(phi_next_star)  # (m, k)
        i_idx, j_idx = np.nonzero(mask)
        G = g * (z(phi_next_star)[i_idx] - z(phi_next_sub[i_idx, j_idx]))  # (c, k)
        r = r_star[i_idx] - r_sub[i_idx, j_idx]  # (c,)

        # Bellman residual rows: [u_i, (1 - gamma)] . [theta, b] - R*_i (b: the intercept).
        nb = 1 if self.fit_intercept else 0
        Ub = np.concatenate([U, np.full((m, nb), 1.0 - g)], 1)
        prog = MathematicalProgram()
        theta = prog.NewContinuousVariables(k, "theta")
        intercept = prog.NewContinuousVariables(nb, "b")
        delta = prog.NewContinuousVariables(1, "delta")
        x = np.concatenate([theta, intercept, delta])
        # 0.5 x^T Q x + q^T x == -delta + beta ||Ub [theta; b] - R*||^2 + alpha ||theta||^2 - c
        n = k + nb
        Q = np.zeros((n + 1, n + 1))
        Q[:n, :n] = 2.0 * self.beta * Ub.T @ Ub
        Q[:k, :k] += 2.0 * self.alpha * np.eye(k)
        q = np.concatenate([-2.0 * self.beta * Ub.T @ r_star, [-1.0]])
        prog.AddQuadraticCost(Q, q, x, is_convex=True)
        # Margins: g_ij . theta - delta >= -r_ij (the intercept cancels).
        A = np.concatenate([G, np.zeros((n_con, nb)), -np.ones((n_con, 1))], 1)
        prog.AddLinearConstraint(A, -r, np.full(n_con, np.inf), x)

        solver, options = self._make_solver()
        t0 = time.perf_counter()
        result = solver.Solve(prog, None, options)
        self.solve_time_s_ = time.perf_counter() - t0
        name = solver.solver_id().name()
        if not result.is_success():
            raise QPSolveError(f"eq. 7 QP ({n + 1} variables, {n_con} constraints): solver "
                               f"{name} failed with status {result.get_solution_result().name}")
        sol = result.GetSolution(x)
        if not np.isfinite(sol).all():
            raise QPSolveError(f"eq. 7 QP: solver {name} returned a non-finite solution")
        self.theta_ = sol[:k].copy()
        self.intercept_ = float(sol[k]) if nb else 0.0
        self.delta_ = float(sol[n])
        self.mean_ = mean
        self.scale_ = scale
        res = Ub @ sol[:n] - r_star
        self.objective_ = float(self.delta_ - self.beta * res @ res
                                - self.alpha * self.theta_ @ self.theta_)
        self.n_constraints_ = n_con
        self.n_variables_ = n + 1
        self.solver_name_ = name
        return self

    def predict(self, phi) -> np.ndarray:
        """V(s) = theta_ . (phi(s) - mean_) / scale_ + intercept_ for rows phi (n, k): (n,)."""
        check_is_fitted(self)
        phi = np.asarray(phi, float)
        if phi.ndim != 2 or phi.shape[1] != self.n_features_in_:
            raise ValueError(f"phi must have shape (n, {self.n_features_in_}), got {phi.shape}")
        return ((phi - self.mean_) / self.scale_) @ self.theta_ + self.intercept_

    def margins(self, r_star, phi_next_star, r_sub, phi_next_sub) -> np.ndarray:
        """The constrained quantity R* + gamma V(s'*) - R_ij - gamma V(s'_ij): (m, J).
        At the solution every used slot is >= delta_ (up to the solver's tolerance)."""
        check_is_fitted(self)
        r_sub = np.asarray(r_sub, float)
        m, J = r_sub.shape
        v_star = self.predict(np.asarray(phi_next_star, float))
        v_sub = self.predict(np.asarray(phi_next_sub, float).reshape(m * J, -1)).reshape(m, J)
        g = self.gamma
        return (np.asarray(r_star, float) + g * v_star)[:, None] - r_sub - g * v_sub

    def _check_params(self):
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            raise ValueError(f"alpha must be > 0, got {self.alpha!r}")
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise ValueError(f"beta must be >= 0, got {self.beta!r}")
        if not (0 <= self.gamma < 1):
            raise ValueError(f"gamma must be in [0, 1), got {self.gamma!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {self.solver!r}")

    def _make_solver(self):
        options = SolverOptions()
        if self.solver == "clarabel":
            solver = ClarabelSolver()
            if self.max_iter is not None:
                options.SetOption(ClarabelSolver.id(), "max_iter", int(self.max_iter))
        else:
            solver = OsqpSolver()
            options.SetOption(OsqpSolver.id(), "eps_abs", 1e-6)
            options.SetOption(OsqpSolver.id(), "eps_rel", 1e-6)
            if self.max_iter is not None:
                options.SetOption(OsqpSolver.id(), "max_iter", int(self.max_iter))
        if not solver.available() or not solver.enabled():
            raise QPSolveError(f"eq. 7 QP: solver {solver.solver_id().name()} is not available")
        return solver, options


def _as_2d(a, name: str) -> np.ndarray:
    a = np.asarray(a, float)
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty 2-d array, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains non-finite values")
    return a


def _as_nd(a, name: str, shape: tuple) -> np.ndarray:
    a = np.asarray(a, float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if name != "phi_next_sub" and not np.isfinite(a).all():
        raise ValueError(f"{name} contains non-finite values")
    return a


def select_suboptimal(reachable: np.ndarray, chosen: int, n: int,
                      rng: np.random.Generator) -> np.ndarray:
    """The sub-optimal instances of one demonstration used in eq. 7 (section IV.B: three).

    Rule: ``n`` distinct candidates drawn uniformly at random, without replacement, from the
    demonstration's reachable candidates other than the expert's choice (all of them when
    fewer than ``n`` exist); unreachable candidates are never used, the expert would not
    consider them and the reward already rules them out.  ``rng`` is one
    numpy.random.default_rng(seed) consumed in demonstration order, so a seed fixes the
    whole selection.  Returns sorted candidate indices.
    """
    pool = np.flatnonzero(np.asarray(reachable, bool))
    pool = pool[pool != int(chosen)]
    if len(pool) <= n:
        return pool
    return np.sort(rng.choice(pool, size=n, replace=False))
