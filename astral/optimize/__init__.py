"""The optimizer: a CasADi NLP whose model IS the analytic propagator (design principle 1).

The end state of a (multi-arc) trajectory is computed by one function, `endpoint`, that
chains the public analytic arc kernels (`analytic.averaged.arc`, `analytic.linear.arc_linear`,
`arc_second`) and exact Kepler coasts (`elements.kepler_coast`). The same
function runs on numpy arrays (the vectorized initial-guess grid) and on CasADi SX
symbols (the NLP, exact first and second derivatives by CasADi, IPOPT or sqpmethod).

Decision variables (internal, per arc i): beta_i, gamma_i (rad), the arc length len_i
(thrust arcs: the slow angle phit = eps*phi, so the analytic escape is a plain bound
independent of eps; coasts: phi), the initial elements f0, e0, w0 (rad) and log(eps).
Every case-dependent number (eps when fixed, the initial elements, fixed angles and
lengths, the target, max_days, the scales) is an NLP parameter: one NLP per `Shape`,
reused across cases (`Optimizer`, `solve_case`).

Targets: radius r_f (u r_f = 1), orbit (any of p or a, e, omega_deg of the osculating
orbit at arrival), point (r, phi_deg [+ t_days]) and max_days (t <= t_max). Objectives:
min_time, min_epsilon, max_radius, min_dv, feasible. min_dv is the revolution-averaged
  dv = eps int u^alpha dt = int f^(alpha-3/2) M_(alpha-2)(e) dphit
(dt/dphi = sqrt(k)/u^2, u = f(1 + e cos theta), k = f, averaged over theta at frozen
slow variables), by Gauss-Legendre quadrature over the method's slow solution.

Planet targets (target.body, mode flyby | rendezvous) for launch-date scans: the initial
state is the departure body's planar state plus the launch excess speed (vinf, vang: NLP
parameters, or decision variables via optimize.vary vinf_kms, vinf_angle_deg). The target
planet is its planar osculating conic at a reference epoch, propagated on the symbols by
Kepler's equation (`planet_at`, fixed Newton steps); flyby: r = r_p(t), phi = phi_p(t) + 2 pi N
(N from the grid, best of N_TRY), rendezvous adds v_r, v_t. After a solve the conic is
re-osculated at the arrival epoch and the NLP re-solved until the true-ephemeris miss is below
MISS_TOL. No case is warm-started from another (rows do not depend on the order of cases).

Every optimum is re-propagated with `astral.propagate.numeric.propagate`: miss_numeric is always the
numeric miss of the analytic optimum whose numbers are in the row (angle_deg, t_days, ...).
With refine, shooting on the numeric propagator makes it exact: the refined trajectory is in
the *_refined columns (miss_numeric_refined < REFINE_TOL, t_days_refined, angle_deg_refined, ...).
valid / validity judge the analytic numbers of the contract columns (domain checks, miss_numeric
against expected_error); a converged refine leaves `valid` as it was (those columns are still the
analytic ones), sets valid_refined = True and validity = "analytic: <reason or ok> ; refined:
exact (numeric)". A refine that does not converge makes the row failed.

Scans solve the cases of a chunk together (`CaseSolver.solve_many`, `batch`): for the shapes the
batch covers (radius targets min_time / feasible / min_epsilon, max_radius, orbit targets of p;
`batch.covers`) the grid of every case is one numpy evaluation, a vectorized Newton-SQP (`newton`)
certifies each case's local optimum (the IPOPT optimum to 1e-8, tests/test_batch.py), the domain
checks are one analytic propagation of all optima (`batch_validity`) and the numeric re-check goes
through one function (`report.numeric_end_states`); a case the batch does not certify takes the
IPOPT path.

Layout: `options` (tuning constants), `shape` (what one NLP is built for), `model` (endpoint,
constraints, objective), `optimizer` (the NLP, grid and starts), `planet` (planet targets),
`report` (row numbers, numeric re-check, validity), `refine` (numeric shooting). Optimizers
are cached by Shape in an `OptimizerCache` that the caller owns (no module state).
"""
from __future__ import annotations

import gc
import math
import threading
import time
from collections import OrderedDict

from ..blas import one_thread
from ..errors import OptimizeInputError, ScenarioError
from ..settings import DEFAULT
from .optimizer import Optimizer, refine_of
from .options import MAX_SHAPES
from ..tables import number
from .report import _row_fail
from . import tiers
from .seeds import Seeded, start_of_row
from .shape import Shape, sense, shape_of

__all__ = ["CaseSolver", "Optimizer", "OptimizerCache", "Seeded", "Shape", "cases_of", "optimize_table",
           "result_table", "row_value", "shape_of", "solve_case", "solve_scenario"]


def _release_memory():
    """Hand freed heap back to the system (glibc malloc_trim, found in the running process;
    elsewhere nothing): the CasADi graphs of an evicted Optimizer are freed, but glibc keeps the
    pages without it."""
    import ctypes
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


class OptimizerCache:
    """Optimizers by Shape, built on first use. Owned by the caller: one per `astral optimize`
    run, one per scan worker. `last_optimum[shape]` keeps the last planet-target optimum for
    inspection only: no case starts from another case's answer, so a row never depends on its
    neighbours, the chunking, the executor or the order of the cases.

    At most `max_shapes` Optimizers are kept (least recently used evicted, with its batch and
    last optimum): each holds its CasADi graphs, 100-250 MB, so a scan or an audit over many
    shapes (alpha values, objectives, target kinds) keeps its memory bounded instead of growing
    by that much per shape (an unbounded cache reached 20 GB on the 1050-case audit). Eviction
    changes no row (nothing is warm-started); it costs the shape's NLP build if it comes back."""

    def __init__(self, settings=DEFAULT, ipopt_options=None, jit=False, max_shapes=MAX_SHAPES):
        """jit: the batched search's derivatives from CasADi functions compiled to C (newton.KKTFunctions;
        minutes of compilation per shape) instead of finite differences of the numpy model (fdiff)."""
        if isinstance(max_shapes, bool) or int(max_shapes) < 1:
            raise ValueError(f"max_shapes: expected an integer >= 1, got {max_shapes!r}")
        self.settings = settings
        self.ipopt_options = ipopt_options
        self.jit = jit
        self.max_shapes = int(max_shapes)
        self._by_shape = OrderedDict()
        self._batch = {}
        self.last_optimum = {}     # shape -> the last planet-target optimum (inspection only)
        self.evictions = 0

    def __len__(self):
        return len(self._by_shape)

    def get(self, sh):
        """The Optimizer of a Shape (built on first use; the least recently used one is evicted
        first when max_shapes are held)."""
        opt = self._by_shape.get(sh)
        if opt is not None:
            self._by_shape.move_to_end(sh)
            return opt
        while len(self._by_shape) >= self.max_shapes:
            self._evict()
        opt = self._by_shape[sh] = Optimizer(sh, self, ipopt_options=self.ipopt_options)
        return opt

    def _evict(self):
        old, _opt = self._by_shape.popitem(last=False)
        self._batch.pop(old, None)
        self.last_optimum.pop(old, None)
        self.evictions += 1
        del _opt
        gc.collect()                    # an Optimizer and its parts refer to each other
        _release_memory()

    def batch(self, sh):
        """The BatchSearch of a Shape (built on first use), or None when the batch does not cover it."""
        from .batch import BatchSearch, covers
        if not covers(sh):
            return None
        opt = self.get(sh)
        b = self._batch.get(sh)
        if b is None:
            b = self._batch[sh] = BatchSearch(opt, jit=self.jit)
        return b

    def for_scenario(self, scn, method=None):
        """The Optimizer for the scenario's shape."""
        return self.get(shape_of(scn, method))


def solve_scenario(scn, method=None, refine=None, case=0, cache=None, settings=DEFAULT):
    """Optimize a validated Scenario -> row dict (contract columns + message + extras), under
    astral.blas.one_thread() as every scan row (reentrant): `astral optimize` and `astral scan` give
    a case the same row. Measured: a 3-D porkchop cell (2030-07-21, 650 d) whose refine starts far
    off the planet was refined with the process's BLAS threads and failed under one (SLSQP and least
    squares round differently), so the two commands disagreed."""
    cache = OptimizerCache(settings) if cache is None else cache
    with one_thread():
        return cache.for_scenario(scn, method).solve(scn, refine=refine, case=case)


class CaseSolver:
    """The scan's per-case solver: a Scenario (validated once by the scan) or a raw mapping
    -> row dict. Picklable (workers get a copy with empty caches of their own, which then serve
    all the chunks the worker runs: astral.scan.executors)."""

    def __init__(self, method=None, refine=None, settings=DEFAULT, jit=False):
        self.method, self.refine, self.settings, self.jit = method, refine, settings, jit
        self._caches = {}

    def __getstate__(self):
        return {"method": self.method, "refine": self.refine, "settings": self.settings, "jit": self.jit,
                "_caches": {}}

    @property
    def cache(self):
        """This solver's OptimizerCache for the calling thread (built on first use, never pickled):
        a Dask worker with several threads runs chunks side by side on its one copy of the solver,
        and an Optimizer (its NLP solver, its iteration callback) serves one call at a time."""
        tid = threading.get_ident()
        c = self._caches.get(tid)
        if c is None:
            c = self._caches[tid] = OptimizerCache(self.settings, jit=self.jit)
        return c

    def batches(self, scn):
        """Whether solve_many solves this case (a Scenario or raw mapping) together with others of
        its shape (the batched search covers the shape; no refine, no multistart): the scan's
        default chunk size follows from it (astral.scan.executors.default_chunk_size). A case
        that cannot be read says True (it fails as its own row when solved)."""
        from .batch import covers, takes
        try:
            scn = _scenario(scn)
            return not self.refine and takes(scn) and covers(shape_of(scn, self.method))
        except Exception:  # noqa: BLE001
            return True

    def __call__(self, scn):
        """One case -> row dict (the batch path with a batch of one: the same row as in any chunk)."""
        return self.solve_many([scn])[0]

    def solve_many(self, payloads):
        """Cases (Scenarios or raw mappings) -> rows, in order: the cases are grouped by Shape, the
        shapes the batch covers are solved together (astral.optimize.batch), the others and the
        cases the batch does not certify one by one on the IPOPT path, one shape after the other
        (so a bounded OptimizerCache builds each shape once per call). A row never depends on the
        other cases of the call (no case starts from another's answer), nor on the process's
        BLAS threads (computed under astral.blas.one_thread())."""
        with one_thread():
            return self._solve_many(payloads)

    def _solve_many(self, payloads):
        from .batch import takes
        n = len(payloads)
        rows, scns, groups, spent = [None] * n, [None] * n, {}, {}
        t0 = [time.perf_counter()] * n
        for i, scn in enumerate(payloads):
            if isinstance(scn, Seeded):          # a case solved from other cases' optima (scan polish)
                rows[i] = self.solve_seeded(scn.scenario, scn.seeds)
                continue
            try:
                scn = _scenario(scn)
                scns[i] = scn
                groups.setdefault(shape_of(scn, self.method), []).append(i)
            except Exception as exc:  # noqa: BLE001
                rows[i] = self._failed(scn, exc, t0[i])
        work = list(groups.items())
        while work:
            sh, idx = work.pop(0)
            ts = time.perf_counter()
            try:
                b = None if self.refine else self.cache.batch(sh)
                grids = {}             # the grids of the cases the batch leaves (BatchSearch.solve)
                got = b.solve([scns[i] for i in idx], [scns[i].name for i in idx], self.settings, grids) \
                    if b is not None else [None] * len(idx)
            except Exception:  # noqa: BLE001 -- the batch failed as a whole: every case alone
                got, grids = [None] * len(idx), {}
            grids = {idx[j]: g for j, g in grids.items()}
            ms = 1e3 * (time.perf_counter() - ts) / len(idx)
            retry = {}                 # optima not certified on this shape's tier (optimize.tiers): the
            for i, r in zip(idx, got):     # trajectory leaves the fast tables' domain, or the coarse slow
                to = tiers.retry(sh, r) if r is not None else None     # steps miss the method's numbers
                if to is not None:
                    retry.setdefault(to, []).append(i)
                elif r is not None:
                    r["solve_ms"] = ms + spent.pop(i, 0.0)
                    rows[i] = r
            if retry:                  # the same pipeline on the full tables or steps, after this shape
                for to, ids in retry.items():
                    for i in ids:
                        spent[i] = spent.get(i, 0.0) + ms
                    work.append((to, ids))
                again = {i for ids in retry.values() for i in ids}
                idx = [i for i in idx if i not in again]
            for i in idx:      # the shape's other cases now, while its Optimizer is in the cache
                single = rows[i] if rows[i] is not None and not takes(scns[i]) else None
                if rows[i] is None or single is not None:
                    t = time.perf_counter()
                    try:
                        rows[i] = self.cache.get(sh).solve(scns[i], refine=self.refine, case=scns[i].name,
                                                           grid=grids.get(i))
                        rows[i]["solve_ms"] = rows[i].get("solve_ms", 0.0) + spent.pop(i, 0.0)
                        if single is not None:          # multistart: never worse than the single start
                            total = single["solve_ms"] + rows[i].get("solve_ms", 0.0)
                            rows[i] = better_row(rows[i], single, sh.objective)
                            rows[i]["solve_ms"] = total
                    except Exception as exc:  # noqa: BLE001
                        rows[i] = self._failed(scns[i], exc, t)
        return rows

    def solve_seeded(self, scn, seeds):
        """A planet-target case solved from the analytic optima of other cases' rows (`seeds`, rows
        of the same shape: its porkchop neighbours, astral.scan.polish) instead of its grid's starts,
        one solve per seed (refine as the case says) -> the best row, its `start` column naming the
        seed ('neighbour <case>'); a failed row when no seed gives a start (another shape, a row
        without a solution). The row depends on the case and the seeds' columns only."""
        t0 = time.perf_counter()
        with one_thread():
            try:
                scn = _scenario(scn)
                opt = self.cache.for_scenario(scn, self.method)
                sh = opt.shape
                refine = refine_of(scn, self.refine)
                val, bounds = opt.case_values(scn)
                best = None
                for seed in seeds:
                    x0 = start_of_row(sh, seed, val) if sh.target == "body" else None
                    if x0 is None:
                        continue
                    base = {"case": scn.name, "objective_name": sh.objective, "method": sh.method}
                    ts = time.perf_counter()
                    revs = number(seed, "planet_revs")
                    start = (x0, 0.0 if revs is None else revs)
                    row = opt._solve_body(scn, dict(val), bounds, base, ts, refine, start=start)
                    at = sh                           # beyond the fast tables' domain, the coarse steps':
                    while (again := tiers.retry(at, row)) is not None:     # again (at most tier, then steps)
                        at = again
                        row = self.cache.get(at)._solve_body(scn, dict(val), bounds, dict(base), ts,
                                                             refine, start=start)
                    row["start"] = f"neighbour {seed.get('case', '')}"
                    best = row if best is None else better_row(best, row, sh.objective, refined=True)
            except Exception as exc:  # noqa: BLE001 -- a failed case is a row
                return self._failed(scn, exc, t0)
        if best is None:
            return _row_fail({"case": getattr(scn, "name", "<case>")}, "failed",
                             "no seed gives a start (another shape, or seeds without a solution)", t0)
        best["solve_ms"] = 1e3 * (time.perf_counter() - t0)
        return best

    @staticmethod
    def _failed(scn, exc, t0):
        name = getattr(scn, "name", None) or (scn.get("name", "<case>") if isinstance(scn, dict) else "<case>")
        if isinstance(exc, OptimizeInputError):
            return _row_fail({"case": name}, "failed", f"{exc.key}: {exc}", t0)
        return _row_fail({"case": name}, "failed", f"{type(exc).__name__}: {exc}", t0)


def _scenario(payload):
    """A case's Scenario: itself, or its raw mapping validated (the scan hands either)."""
    from ..scenario import Scenario, validate_mapping
    if isinstance(payload, Scenario):
        return payload
    return validate_mapping(payload, payload.get("name", "<case>") if isinstance(payload, dict) else "<case>")


def row_value(row, objective, refined=False):
    """A row's objective for comparisons, smaller is better (sense): +inf without an optimum (or
    without a number in its objective column); with refined, the exact (refined) objective where
    the row has one. Rows of numbers or of CSV strings alike."""
    if row.get("status") != "optimal":
        return math.inf
    for k in ("objective_refined", "objective") if refined else ("objective",):
        v = number(row, k)
        if v is not None:
            return sense(objective) * v
    return math.inf


def better_row(row, single, objective, refined=False):
    """The multistart row, or the batch's single-start optimum where that is strictly better (an
    optimum where the multistart found none, or a better objective by more than 1e-9 relative).
    Measured on 60 random radius cases: IPOPT's multistart from the batch's own best grid point
    ended at a worse local optimum on 2 (977.96 against 1115.40 days, 2959.73 against 2970.38).
    refined: compare the exact objectives where refined (row_value)."""
    if single.get("status") != "optimal":
        return row
    if row.get("status") != "optimal":
        return single
    a, b = (row_value(r, objective, refined) for r in (single, row))
    return single if a < b - 1e-9 * abs(b) else row


def solve_case(scn, method=None, refine=None, settings=DEFAULT):
    """One case (Scenario or raw mapping) -> row dict, with a fresh cache."""
    return CaseSolver(method, refine, settings)(scn)


def cases_of(scn):
    """(cases, warnings) of a scenario for astral optimize: [(scanned, Scenario)], itself alone
    (scanned = {}) or its scan.grid x zip product expanded by astral.scenario.expand, the one
    expansion `astral scan` uses (exclusive keys such as model.epsilon / model.accel_mm_s2
    included). scan.departure dates are not expanded here (a warning says so: date scans are
    `astral scan`'s, with streaming output and resume); the scenario's own departure.date is used."""
    from ..scenario import validate_mapping
    from ..scenario.expand import expand_cases
    sc = scn.model.scan
    warn = ["scan.departure is ignored by astral optimize (use astral scan)"] if sc and sc.departure else []
    if sc is None or not (sc.grid or sc.zip):
        return [({}, scn)], warn
    raw = dict(scn.raw)
    raw["scan"] = {k: v for k, v in raw["scan"].items() if k in ("grid", "zip")}
    try:
        cases = expand_cases(raw)
    except ValueError as exc:
        raise ScenarioError(scn.path, [("scan", str(exc))]) from None
    return [(c.scanned, validate_mapping(c.scenario, scn.path)) for c in cases], warn


def result_table(rows, scanned=()):
    """Rows -> DataFrame in the scan's column order (astral.tables.order_columns: scanned keys
    first, then the contract's columns, extras, message)."""
    import pandas as pd

    from ..tables import order_columns
    df = pd.DataFrame(list(rows))
    return df[order_columns(df.columns, scanned)]


def optimize_table(path, method=None, refine=None, settings=DEFAULT):
    """astral optimize as a table: (DataFrame with the scanned columns first, warnings). An
    optimize section that cannot be built is bad input naming its key (ScenarioError)."""
    from ..scenario import Scenario, load
    scn = path if isinstance(path, Scenario) else load(path)
    path = scn.path
    if scn.model.target is None or scn.model.optimize is None:
        raise ScenarioError(path, [("optimize", "astral optimize needs a target and an optimize section")])
    cases, warnings = cases_of(scn)
    cache = OptimizerCache(settings)
    rows = []
    for i, (scanned, c) in enumerate(cases):
        try:
            row = solve_scenario(c, method=method, refine=refine, case=i, cache=cache)
        except OptimizeInputError as exc:
            raise ScenarioError(path, [(exc.key, str(exc))]) from None
        except Exception as exc:  # noqa: BLE001 -- a failed case is a row (design principle 6)
            row = _row_fail({"case": i}, "failed", f"{type(exc).__name__}: {exc}", time.perf_counter())
        rows.append(dict(scanned, **row))
    keys = list(dict.fromkeys(k for sc, _c in cases for k in sc))
    return result_table(rows, keys), warnings
