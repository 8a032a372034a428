"""The eq. 7 QP (learning/value_function.py) on hand-made problems with known optima."""

import numpy as np
import pytest
from scipy.optimize import minimize
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)

from footdrake.learning.value_function import Eq7ValueFunction, QPSolveError, select_suboptimal

# One demonstration, one feature, one alternative:
#   phi(s) = 2, phi(s'*) = 1, phi(s'_a) = 0, R* = 1, R_a = 0.5, gamma = 0.5.
# Then u = 2 - 0.5 * 1 = 1.5, g = 0.5 * (1 - 0) = 0.5, r = 0.5.
TINY = dict(phi_s=[[2.0]], r_star=[1.0], phi_next_star=[[1.0]], r_sub=[[0.5]],
            phi_next_sub=[[[0.0]]])


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_tiny_problem_without_intercept_matches_closed_form(solver):
    # min -delta + beta (1.5 theta - 1)^2 + alpha theta^2  s.t. delta <= 0.5 theta + 0.5.
    # The constraint is active at the optimum, so minimise
    # -0.5 theta - 0.5 + beta (1.5 theta - 1)^2 + alpha theta^2:
    # theta = (g + 2 beta u R*) / (2 beta u^2 + 2 alpha) = (0.5 + 3) / (4.5 + 0.5) = 0.7,
    # delta = 0.5 * 0.7 + 0.5 = 0.85   (alpha = 0.25, beta = 1).
    est = Eq7ValueFunction(alpha=0.25, beta=1.0, gamma=0.5, solver=solver, standardize=False,
                           fit_intercept=False).fit(**TINY)
    assert est.theta_ == pytest.approx([0.7], abs=1e-5), f"{solver}: theta {est.theta_}"
    assert est.delta_ == pytest.approx(0.85, abs=1e-5), f"{solver}: delta {est.delta_}"
    assert est.intercept_ == 0.0
    assert est.n_constraints_ == 1 and est.n_variables_ == 2
    assert est.solve_time_s_ > 0


def test_tiny_problem_with_intercept_matches_closed_form():
    # With the free intercept b the Bellman residual 1.5 theta + 0.5 b - 1 is zeroed, so
    # min -0.5 theta - 0.5 + alpha theta^2 gives theta = 0.5 / (2 alpha) = 1 (alpha = 0.25),
    # delta = 0.5 + 0.5 = 1, b = (1 - 1.5) / 0.5 = -1.
    est = Eq7ValueFunction(alpha=0.25, beta=1.0, gamma=0.5, standardize=False).fit(**TINY)
    assert est.theta_ == pytest.approx([1.0], abs=1e-5)
    assert est.delta_ == pytest.approx(1.0, abs=1e-5)
    assert est.intercept_ == pytest.approx(-1.0, abs=1e-4)
    # V(s) = theta phi + b: V(s) = 1, V(s'*) = 0, V(s'_a) = -1.
    assert est.predict([[2.0], [1.0], [0.0]]) == pytest.approx([1.0, 0.0, -1.0], abs=1e-4)


def _random_problem(seed, m=6, J=3, k=2):
    rng = np.random.default_rng(seed)
    return dict(phi_s=rng.normal(size=(m, k)), r_star=rng.normal(size=m),
                phi_next_star=rng.normal(size=(m, k)), r_sub=rng.normal(size=(m, J)) - 0.5,
                phi_next_sub=rng.normal(size=(m, J, k)))


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_multi_constraint_problem_matches_independent_solver(solver):
    d = _random_problem(1)
    alpha, beta, g = 0.3, 0.7, 0.8
    est = Eq7ValueFunction(alpha=alpha, beta=beta, gamma=g, solver=solver, standardize=False,
                           fit_intercept=False).fit(**d)
    U = d["phi_s"] - g * d["phi_next_star"]
    G = (g * (d["phi_next_star"][:, None, :] - d["phi_next_sub"])).reshape(-1, 2)
    r = (d["r_star"][:, None] - d["r_sub"]).ravel()

    def f(x):
        th, de = x[:2], x[2]
        res = U @ th - d["r_star"]
        return -de + beta * res @ res + alpha * th @ th

    cons = {"type": "ineq", "fun": lambda x: G @ x[:2] + r - x[2]}
    ref = minimize(f, np.zeros(3), constraints=[cons], method="SLSQP",
                   options={"ftol": 1e-12, "maxiter": 500})
    assert ref.success
    got = np.concatenate([est.theta_, [est.delta_]])
    assert got == pytest.approx(ref.x, abs=1e-4), f"{solver}: {got} vs SLSQP {ref.x}"
    assert -est.objective_ == pytest.approx(ref.fun, abs=1e-6)
    # Every margin constraint holds at the solution, within the solver's tolerance, and
    # at least one is active (delta is the smallest margin).
    margins = est.margins(d["r_star"], d["phi_next_star"], d["r_sub"], d["phi_next_sub"])
    assert margins.min() >= est.delta_ - 1e-6, f"{solver}: a margin < delta"
    assert margins.min() == pytest.approx(est.delta_, abs=1e-5), "no active constraint"


def test_standardised_fit_keeps_margins_and_predicts_in_raw_units():
    d = _random_problem(2, m=10, k=3)
    d["phi_s"] = d["phi_s"] * [1.0, 100.0, 1e-3] + [0.0, 5.0, 2.0]
    d["phi_next_star"] = d["phi_next_star"] * [1.0, 100.0, 1e-3] + [0.0, 5.0, 2.0]
    d["phi_next_sub"] = d["phi_next_sub"] * [1.0, 100.0, 1e-3] + [0.0, 5.0, 2.0]
    est = Eq7ValueFunction().fit(**d)
    assert est.scale_.shape == (3,) and (est.scale_ > 0).all()
    margins = est.margins(d["r_star"], d["phi_next_star"], d["r_sub"], d["phi_next_sub"])
    assert margins.min() >= est.delta_ - 1e-6
    phi = d["phi_s"]
    assert est.predict(phi) == pytest.approx(
        ((phi - est.mean_) / est.scale_) @ est.theta_ + est.intercept_)


def test_sub_mask_drops_padding_slots():
    d = _random_problem(3, m=4, J=3)
    mask = np.array([[1, 1, 1], [1, 0, 0], [1, 1, 0], [1, 1, 1]], bool)
    d["r_sub"][~mask] = np.nan  # padding must never reach the QP
    est = Eq7ValueFunction().fit(**d, sub_mask=mask)
    assert est.n_constraints_ == int(mask.sum())
    margins = est.margins(d["r_star"], d["phi_next_star"], np.nan_to_num(d["r_sub"]),
                          d["phi_next_sub"])
    assert margins[mask].min() >= est.delta_ - 1e-6


def test_errors_are_loud():
    d = _random_problem(4)
    with pytest.raises(ValueError, match="at least one sub-optimal"):
        Eq7ValueFunction().fit(**d, sub_mask=np.zeros((6, 3), bool))
    with pytest.raises(ValueError, match="phi_next_star"):
        Eq7ValueFunction().fit(d["phi_s"], d["r_star"], d["phi_next_star"][:, :1], d["r_sub"],
                               d["phi_next_sub"])
    with pytest.raises(ValueError, match="gamma"):
        Eq7ValueFunction(gamma=1.0).fit(**d)
    with pytest.raises(ValueError, match="solver"):
        Eq7ValueFunction(solver="cvx").fit(**d)
    for solver, name in (("clarabel", "Clarabel"), ("osqp", "OSQP")):
        with pytest.raises(QPSolveError, match=f"{name} failed with status kIterationLimit"):
            Eq7ValueFunction(solver=solver, max_iter=1).fit(**_random_problem(5, m=20, k=5))


def test_sklearn_contract():
    est = Eq7ValueFunction(alpha=0.5, solver="osqp")
    check_no_attributes_set_in_init("Eq7ValueFunction", est)
    check_parameters_default_constructible("Eq7ValueFunction", est)
    check_get_params_invariance("Eq7ValueFunction", est)
    check_set_params("Eq7ValueFunction", est)
    assert est.get_params()["alpha"] == 0.5
    assert est.set_params(beta=0.25) is est and est.beta == 0.25
    with pytest.raises(NotFittedError):
        est.predict([[0.0]])
    d = _random_problem(6)
    assert est.fit(**d) is est, "fit must return self"
    c = clone(est)
    assert c.get_params() == est.get_params()
    assert not hasattr(c, "theta_"), "clone must not copy learned attributes"


def test_select_suboptimal_is_seeded_and_excludes_expert_and_unreachable():
    reach = np.zeros(20, bool)
    reach[[1, 3, 4, 7, 8, 12]] = True
    a = select_suboptimal(reach, 4, 3, np.random.default_rng(0))
    b = select_suboptimal(reach, 4, 3, np.random.default_rng(0))
    assert np.array_equal(a, b), "same seed, same selection"
    assert len(a) == 3 and len(set(a)) == 3
    assert 4 not in a and reach[a].all()
    assert np.array_equal(select_suboptimal(reach[:5], 4, 3, np.random.default_rng(1)), [1, 3])
