"""The planet NLPs' iteration callback (optimize.stallstop.StallStop): which starts it stops."""
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from astral.optimize.options import STALL_IT, STALL_VIOL
from astral.optimize.stallstop import StallStop


def _run(stall_above, fs, viol):
    """Feed the callback iterates with objectives fs and one constraint violated by viol -> the
    iteration it stops at (None: never)."""
    opt = SimpleNamespace(stall_above=stall_above, lbg=np.zeros(1), ubg=np.zeros(1))
    cb = StallStop(opt, 2, 1, 1)
    cb.it, cb.f_min = 0, np.inf
    for k, f in enumerate(fs, 1):
        arg = {"x": ca.DM.zeros(2), "f": ca.DM(f), "g": ca.DM(viol), "lam_x": ca.DM.zeros(2),
               "lam_g": ca.DM.zeros(1), "lam_p": ca.DM.zeros(1)}
        if cb.eval([arg[n] for n in ca.nlpsol_out()])[0]:
            return k
    return None


@pytest.mark.parametrize("above, fs, viol, stop", [
    (None, [5.0] * 40, 1.0, None),                    # no threshold: never stopped
    (-np.inf, [5.0] * 40, 1.0, STALL_IT),             # the expensive methods: stopped at STALL_IT
    (-np.inf, [5.0] * 40, 0.5 * STALL_VIOL, None),    # ... unless near the target
    (3.0, [5.0] * 40, 1.0, STALL_IT),                 # above the best optimum all along: stopped
    (3.0, [5.0] * 10 + [2.0] + [5.0] * 29, 1.0, None),   # once below it: a start on its way, kept
    (3.0, [5.0] * STALL_IT + [2.0] + [5.0] * 19, 1.0, STALL_IT),
    (3.0, [np.nan] * 40, 1.0, STALL_IT),             # NaN objectives never count as below
])
def test_stall_stop_rule(above, fs, viol, stop):
    assert _run(above, fs, viol) == stop
