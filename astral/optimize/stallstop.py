"""The IPOPT iteration callback of planet NLPs: exploratory starts that stall are stopped, and a
Ctrl-C inside an IPOPT iteration stops the solve (Optimizer._nlp re-raises it)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from .newton import max_violation
from .options import STALL_IT, STALL_VIOL


class StallStop(ca.Callback):
    """IPOPT iteration callback: an exploratory start is stopped once it has run STALL_IT
    iterations with the scaled constraint violation still above STALL_VIOL and its scaled
    objective above opt.stall_above at every iteration so far. opt.stall_above (set per start by
    planet's _solve_body): None, never stopped; -inf, the expensive methods' starts whatever their
    objective (such starts end Infeasible_Problem_Detected after 60-150 iterations, converging
    ones are below 1e-3 by then); semi's later starts, SCREEN_MARGIN above the best optimum found
    (a start that converges dips far below it on the way)."""

    def __init__(self, opt, nx, ng, npar):
        ca.Callback.__init__(self)
        self.opt, self.nx, self.ng, self.npar, self.it, self.f_min = opt, nx, ng, npar, 0, np.inf
        self.interrupted = False
        self.construct("astral_stall", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        size = {"f": 1, "lam_p": self.npar, "g": self.ng, "lam_g": self.ng}.get(n, self.nx)
        return ca.Sparsity.dense(size, 1)

    def eval(self, arg):
        try:
            self.it += 1
            opt = self.opt
            if opt.stall_above is not None:
                f = float(arg[ca.nlpsol_out().index("f")])
                self.f_min = min(self.f_min, f) if f == f else self.f_min
                if self.it >= STALL_IT and not self.f_min <= opt.stall_above:
                    g = np.array(arg[ca.nlpsol_out().index("g")]).ravel()
                    v = float(max_violation(g, opt.lbg, opt.ubg))
                    if not v <= STALL_VIOL:
                        return [1]
            return [0]
        except KeyboardInterrupt:       # Ctrl-C during the solve: stop IPOPT now, _nlp re-raises
            self.interrupted = True
            return [1]
