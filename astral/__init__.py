"""astral: optimized low-thrust trajectories from approximate closed-form solutions.

The mathematics is W. Stavro's 1969 thesis (two-variable asymptotic expansion of
heliocentric motion under a small thrust acceleration ~ r^-alpha), corrected where
the thesis is wrong (docs/errata.md) and always measured against the numeric
propagator of the exact equations.
"""
__version__ = "0.1.0"

import casadi as _ca

try:  # CasADi symbols pass through numpy ufuncs (design principle 1)
    _ca.GlobalOptions.setNumpyMode(1)
except AttributeError:  # older casadi: legacy behaviour is what we rely on
    pass
