"""eq. (15) is written once and evaluates on numpy arrays and on CasADi symbols alike."""
import casadi as ca
import numpy as np

import astral  # noqa: F401  (sets casadi's numpy mode)
from astral.core.dynamics import rhs


def test_rhs_numpy_vectorized_equals_scalar_and_casadi():
    rng = np.random.default_rng(3)
    Y = np.column_stack([rng.uniform(0.5, 1.5, 20), rng.uniform(-0.1, 0.1, 20), rng.uniform(0.5, 1.5, 20),
                         rng.uniform(0, 10, 20), rng.uniform(-0.05, 0.05, 20), rng.uniform(-0.05, 0.05, 20)]).T
    args = (1.4, 0.03, 0.8, 0.5, 0.33)
    vec = np.array(rhs(Y, *args))
    y = ca.SX.sym("y", 6)
    F = ca.Function("F", [y], [ca.vertcat(*[ca.SX(v) for v in rhs(y, *args)])])
    for j in range(Y.shape[1]):
        scalar = np.array(rhs(Y[:, j], *args))
        assert np.allclose(vec[:, j], scalar, rtol=1e-15, atol=0)
        assert np.allclose(np.array(F(Y[:, j])).ravel(), scalar, rtol=1e-13, atol=1e-15)
    # exact CasADi Jacobian vs central differences of the numpy path
    J = ca.Function("J", [y], [ca.jacobian(F(y), y)])
    y0 = Y[:, 0]
    h = 1e-6
    fd = np.column_stack([(np.array(rhs(y0 + h * e, *args)) - np.array(rhs(y0 - h * e, *args))) / (2 * h)
                          for e in np.eye(6)])
    assert np.allclose(np.array(J(y0)), fd, rtol=1e-6, atol=1e-8)
