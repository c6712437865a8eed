"""The semi methods' search tiers: tables fitted where the orbits are, and fewer slow steps.

The semi / semi3 tables (analytic.semi_tables, notes §6) span the whole table domain e <= 0.9:
Chebyshev fits in W = rho^2 of degree 20 (rates) and 14 (periodic parts) and up to 32 harmonics
of the periodic parts (series in z = rho exp(i theta), the m-th term of order rho^m). Launches
and transfers mostly stay at e <= 0.4. There the same quantities fitted over W <= rho^2(0.4)
(9x less) converge ~10x faster per degree and need only the harmonics m <= 19 (the others fall
below the rows' threshold by themselves): semi_tables.FAST, degrees 8 and 6, is smaller and
as accurate there as the full tables or more (measured against the spectral reference, relative:
the rates to 1.6e-10 against 1.2e-8 at alpha 0 and 2.5e-14 against 2.6e-14 at 1.4, the periodic
parts to 1.6e-7 against 6.3e-5 and 5.2e-10 against 1.4e-8; tests/test_semi_tiers.py). The semi3
NLP's expression graph is mostly table lookups, so the search runs on FAST (the grids, the batch
and the NLP alike: the same formulas on the other tables) -- the Mars flyby's NLP Hessian has
611k SX instructions against 1585k and takes 0.43x its time per call (measured).

A case whose start or target already lies beyond FAST.e_max (shape.e_guess: the start's e and
that of the ellipse between the start and target radii; a Jupiter flyby's is 0.68) is searched on
the full tables from the start. Every optimum the fast tables' search returns is certified on
its trajectory: the validity check's re-propagation (Report._domain, batch_validity for the
batch: the method on the full tables) gives the largest osculating e along it; above FAST.e_max the case is solved again on the full
tables (Optimizer.solve for the IPOPT path; CaseSolver regroups the batch's cases), so no row's
numbers come from fits outside their domain. (Just beyond it the fits extrapolate smoothly: the
Chebyshev terms grow like T_n(x), x = 1.2 at e = 0.42.)

What a fast-tier row is: the semi / semi3 method on tables as accurate as the full ones or more.
Its numbers differ from the full tables' by less than the method's own error: measured along
semi3 arcs from e0 = 0 .. 0.4 (eps 0.001 .. 0.004; tests/test_semi_tiers.py) by at most 4.5e-5
of the method's error at alpha 0 and 3.2e-6 of it at alpha 1.4; on the Mars window's optima the
analytic t_days by <= 8e-6 days (1.3e-4 of t_days - t_days_refined, the method's error there;
measured before the full tables' fits were weighted, semi_tables._fit), the refined ones by the
refine's tolerance.

The slow steps. The NLP integrates the slow flow in a fixed number of DOP853 steps (shape.steps;
options.N_SEMI = 6 resolves tau <= 0.6). Planet, radius, orbit and max_radius targets at alpha >=
COARSE_ALPHA_MIN are searched with N_SEMI_COARSE = 3 (shape.search_steps; the step error measured
in options.N_SEMI_COARSE): the Mars flyby's NLP Hessian has 417k SX instructions instead of 611k,
nlpsol builds in 0.54 s instead of 0.79 s and an IPOPT iteration costs about 0.75x; the batched
radius search's Newton evaluates half the rate calls per point (the radius benchmark's 1000 cases
in 4.4 against 5.2 s in one run, its 980 batch optima within 3.4e-10 of the 6-step ones' flight
times, the statuses and validity identical). Every optimum is certified on it: the validity
check's model_diff (the NLP's end against the method's converged re-propagation) is kept,
relative to the expected error, under STEPS_KEY; above COARSE_FRAC of it the case is solved again
with N_SEMI steps (Optimizer.solve, CaseSolver.solve_many's batch and solve_seeded), so a row's
analytic numbers are never further from the method's than the 6-step search allows (the radius
benchmark's batch optima: at most 4.8e-7 of the expected error, none retried).
"""
from __future__ import annotations

from ..analytic.semi_tables import FAST

from .options import COARSE_FRAC

__all__ = ["E_KEY", "STEPS_KEY", "certified", "full", "is_fast", "retry", "tier_of"]
E_KEY = "_tier_e_max"      # the row keys (internal, removed before a row leaves the optimizer)
STEPS_KEY = "_tier_steps_diff"


def is_fast(sh):
    """Whether the Shape is searched on the fast tier (semi_tables.FAST)."""
    return sh.tier == "fast"


def tier_of(sh):
    """The semi_tables.Tier a Shape's model runs on (None: the full tables)."""
    return FAST if is_fast(sh) else None


def full(sh):
    """The same Shape on the full tables."""
    return sh._replace(tier="")


def certified(row):
    """Whether a row of the fast tier stands: its trajectory's largest e (the validity check's,
    kept under E_KEY) within FAST.e_max, or no optimum to check. The keys are removed."""
    row.pop(STEPS_KEY, None)
    e = row.pop(E_KEY, None)
    return e is None or bool(e <= FAST.e_max)


def retry(sh, row):
    """The Shape to solve a row's case again on, or None when the row stands: the full tables
    where its trajectory left the fast ones' domain (certified), N_SEMI steps where the coarse
    steps' model_diff exceeds COARSE_FRAC of the expected error. The keys are removed."""
    d = row.pop(STEPS_KEY, None)
    change = {} if certified(row) else {"tier": ""}
    if d is not None and not d <= COARSE_FRAC:
        change["steps"] = 0
    return sh._replace(**change) if change else None
