import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def backends_agree():
    """check(build, num, vals): one formula on two backends. build(x) -> CasADi expression of the
    SX vector x, num(v) -> the same as a numpy array; values agree to rounding (1e-13) and the
    Jacobian matches central differences (h = 1e-6, error ~1e-10 relative; asserted 1e-8)."""
    import casadi as ca

    def check(build, num, vals):
        vals = np.asarray(vals, float)
        n = len(vals)
        x = ca.SX.sym("x", n)
        out = build(x)
        F = ca.Function("F", [x], [out, ca.jacobian(out, x)])
        val, jac = (np.array(v) for v in F(vals))
        assert np.max(np.abs(val.ravel() - num(vals))) < 1e-13
        h = 1e-6
        fd = np.column_stack([(num(vals + h * np.eye(n)[i]) - num(vals - h * np.eye(n)[i])) / (2 * h)
                              for i in range(n)])
        assert np.max(np.abs(jac - fd) / (1 + np.abs(fd))) < 1e-8
    return check


@pytest.fixture
def porkchop_cell():
    """cell(date, days) -> the scenario mapping of one cell of scenarios/sep-mars-2030-porkchop.yaml
    (its scan section dropped, departure.date and target.days set)."""
    from pathlib import Path

    import yaml

    def cell(date, days):
        d = yaml.safe_load((Path(__file__).resolve().parent.parent / "scenarios" /
                            "sep-mars-2030-porkchop.yaml").read_text())
        d.pop("scan")
        d["departure"]["date"] = date
        d["target"]["days"] = days
        return d
    return cell


@pytest.fixture
def solve_full():
    """solve(mapping) -> the case's row on the full harmonic tier (optimize.tiers.full: the model
    every fast-tier row is certified against), as optimize.solve_case solves it otherwise: the
    tests that pin a measured search or refine path on one case (a path a 1e-15 change of the
    model can switch) run it there."""
    from astral.blas import one_thread
    from astral.optimize import OptimizerCache, shape_of, tiers
    from astral.scenario import validate_mapping

    def solve(raw):
        scn = validate_mapping(raw, "test")
        with one_thread():
            return OptimizerCache().get(tiers.full(shape_of(scn))).solve(scn, case=0)
    return solve


@pytest.fixture
def rendezvous_3d():
    """A 3-D Mars rendezvous (thrust-coast-thrust, eps = 0.05, launch up to 1 km/s, min time,
    refine on): its mapping (test_threed's NLP and refine, test_taylor_var's shot derivatives)."""
    return dict(name="rdv-3d", model=dict(alpha=1.4, epsilon=0.05),
                thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2),
                                  dict(angle_deg=0, revs=0.2)]),
                departure=dict(body="earth", date="2030-10-01", vinf_kms=1.0),
                target=dict(body="mars", mode="rendezvous", max_days=1200, planar=False),
                optimize=dict(objective="min_time", refine=True,
                              vary=["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", "arcs[2].angle_deg",
                                    "arcs[2].revs", "vinf_kms", "vinf_angle_deg"]))
