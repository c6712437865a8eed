"""The NLP solvers of an Optimizer: CasADi nlpsol options per Shape (IPOPT or sqpmethod), the
cold solver and the warm-started one built on the cold one's derivative functions."""
from __future__ import annotations

import casadi as ca


def solver_options(sh, ipopt_options=None):
    """nlpsol options for a Shape (sh.solver: 'ipopt' or 'sqpmethod'; sh.hessian; planet
    targets fail fast); ipopt_options: IPOPT options on top (OptimizerCache(ipopt_options=...))."""
    if sh.solver == "sqpmethod":
        opts = {"print_time": False, "print_header": False, "print_iteration": False,
                "print_status": False, "qpsol": "qrqp", "qpsol_options": {"print_iter": False,
                                                                           "print_header": False,
                                                                           "error_on_fail": False},
                "convexify_strategy": "regularize",   # exact Hessian is indefinite here
                "max_iter": 100, "tol_pr": 1e-10, "tol_du": 1e-8, "error_on_fail": False}
        if sh.hessian == "limited-memory":
            opts["hessian_approximation"] = "limited-memory"
        return opts
    io = {"print_level": 0, "sb": "yes", "tol": 1e-10, "acceptable_tol": 1e-7,
          "max_iter": 300, "constr_viol_tol": 1e-10, "bound_relax_factor": 0.0,
          "nlp_scaling_method": "gradient-based"}
    if sh.target == "body":
        io["max_iter"] = 150          # planet targets: several starts per case, fail fast
    if sh.hessian == "limited-memory":   # optimize.hessian: L-BFGS, no second derivatives built
        io["hessian_approximation"] = "limited-memory"
    io.update(ipopt_options or {})
    # NaN trial points off the analytic domain are expected: IPOPT backs off (no stderr noise)
    return {"print_time": False, "error_on_fail": False, "ipopt": io, "show_eval_warnings": False}


def build_solver(name, plugin, problem, opts):
    """ca.nlpsol(name, plugin, problem, opts): CasADi differentiates the problem here (the
    build's cost: the gradient, the constraint Jacobian and, with an exact Hessian, the
    Lagrangian's Hessian)."""
    return ca.nlpsol(name, plugin, problem, opts)


def warm_solver(cold, plugin, problem, opts):
    """IPOPT warm-started from a previous solve's point and multipliers (mu_init 1e-6, bound
    pushes 1e-9), on the cold solver's own derivative functions (nlpsol's grad_f / jac_g /
    hess_lag options: no second differentiation, 0.15 s against 0.9 s for the Mars flyby's NLP):
    planet targets' re-solves after the planet's conic is re-osculated, 4-6 iterations against
    11-31 cold on the Mars window, the same optimum (1e-12 in the variables, once 1e-8 along a
    flat direction; measured)."""
    opts = dict(opts, ipopt=dict(opts["ipopt"], warm_start_init_point="yes", mu_init=1e-6,
                                 warm_start_bound_push=1e-9, warm_start_mult_bound_push=1e-9,
                                 warm_start_slack_bound_push=1e-9))
    for key, fun in (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l")):
        if cold.has_function(fun):          # (no Hessian with optimize.hessian: limited-memory)
            opts[key] = cold.get_function(fun)
    return ca.nlpsol("astral_nlp_warm", plugin, problem, opts)
