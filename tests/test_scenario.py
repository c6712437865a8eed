"""Scenario validation: each bad file is refused with the file, the key path and what
is allowed; all problems of a file at once (contract: 'Scenario file')."""
import math
from pathlib import Path

import pytest
import yaml

from astral import scenario
from astral.scenario import ScenarioError

ROOT = Path(__file__).resolve().parents[1]

GOOD = {
    "name": "ok-case",
    "model": {"alpha": 1.4, "epsilon": 0.01},
    "thrust": {"angle_deg": 30},
    "initial": {"elements": {"f": 1.0, "e": 0.1, "omega_deg": 20}},
    "propagate": {"revs": 2, "points": 50},
}


def deep_update(base, upd):
    out = yaml.safe_load(yaml.safe_dump(base))
    for k, v in upd.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        elif v is None:
            out.pop(k, None)
        else:
            out[k] = v
    return out


# (change to GOOD, expected key path, fragment of the message)
BAD = [
    ({"model": {"alpha": 4.5}}, "model.alpha", "less than or equal to 4"),
    ({"model": {"accel_mm_s2": 0.1}}, "model", "only one of epsilon, accel_mm_s2"),
    ({"model": {"epsilon": None}}, "model", "one of epsilon, accel_mm_s2 is required"),
    ({"model": {"speed": 3}}, "model.speed", "unknown key; allowed here: alpha, epsilon"),
    ({"thrust": {"components": {"eta": 0, "zeta": 0, "xi": 0}, "angle_deg": None}},
     "thrust.components", "zero vector"),
    ({"thrust": {"components": {"eta": 1}}}, "thrust", "only one of angle_deg, components, arcs"),
    ({"initial": {"elements": {"f": 1.0, "e": 1.0}}}, "initial.elements.e", "less than 1"),
    ({"initial": {"elements": {"f": -0.5, "e": 0.1}}}, "initial.elements.f", "greater than 0"),
    ({"initial": {"circular": True}}, "initial", "only one of elements, state, circular"),
    ({"propagate": {"revs": 2, "phi_end": 3.0}}, "propagate", "only one of revs, phi_end"),
    ({"propagate": {"points": 1}}, "propagate.points", "greater than or equal to 2"),
    ({"propagate": {"points": "many"}}, "propagate.points", "valid integer"),
    ({"name": "has space"}, "name", "letters, digits"),
    ({"optimize": {"objective": "fastest"}, "target": {"radius": 1.5}},
     "optimize.objective", "'min_time'"),
    ({"optimize": {"objective": "min_time"}}, "target", "optimize needs a target"),
    ({"target": {"radius": 1.5, "body": "mars"}}, "target", "only one of radius, orbit, point, body"),
    ({"target": {"body": "pluto"}}, "target.body", "'mars'"),
    ({"thrust": {"angle_deg": None, "arcs": [{"angle_deg": 10}]}}, "thrust.arcs[0]", "revs, phi"),
    ({"thrust": {"angle_deg": None, "arcs": [{"coast": True, "angle_deg": 5, "revs": 1}]}},
     "thrust.arcs[0]", "coast arc takes no thrust direction"),
    ({"thrust": {"angle_deg": None, "arcs": [{"angle_deg": 5, "revs": 1}]}, "propagate": {"revs": 3}},
     "propagate", "longer than thrust.arcs"),
    ({"scan": {"grid": {"model.beta": [1, 2]}}}, "scan.grid.model.beta", "not a scenario key"),
    ({"scan": {"zip": {"model.alpha": [1, 2], "model.epsilon": [0.1]}}}, "scan", "same length"),
    ({"departure": {"body": "earth", "date": "2030-01-01"}}, "initial", "not both"),
    ({"model": {"epsilon": float("nan")}}, "model.epsilon", "finite"),
]


@pytest.mark.parametrize("change,key,fragment", BAD)
def test_bad_scenarios_name_file_key_and_rule(tmp_path, change, key, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(deep_update(GOOD, change)))
    with pytest.raises(ScenarioError) as info:
        scenario.load(path)
    text = info.value.format()
    lines = [ln for ln in text.splitlines() if ln.startswith(f"{path}: {key}:")]
    assert lines, text
    assert any(fragment in ln for ln in lines), text


def test_all_problems_reported_at_once(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump(deep_update(GOOD, {
        "model": {"alpha": -1, "accel_mm_s2": 0.2, "foo": 1},
        "initial": {"elements": {"f": 1.0, "e": 2.0}},
        "propagate": {"points": 0}})))
    with pytest.raises(ScenarioError) as info:
        scenario.load(path)
    keys = {k for k, _ in info.value.problems}
    assert {"model.alpha", "model.foo", "initial.elements.e", "propagate.points", "model"} <= keys


def test_yaml_syntax_error_and_duplicate_keys(tmp_path):
    p = tmp_path / "syntax.yaml"
    p.write_text("name: x\nmodel: {alpha: 1\n")
    with pytest.raises(ScenarioError, match=r"syntax.yaml: not valid YAML at line"):
        scenario.load(p)
    p.write_text("name: x\nname: y\n")
    with pytest.raises(ScenarioError, match="duplicate key 'name'"):
        scenario.load(p)
    p.write_text("- just\n- a list\n")
    with pytest.raises(ScenarioError, match="must be a YAML mapping"):
        scenario.load(p)
    with pytest.raises(ScenarioError, match="cannot read file"):
        scenario.load(tmp_path / "missing.yaml")


def test_unsafe_yaml_tags_refused(tmp_path):
    p = tmp_path / "evil.yaml"
    p.write_text("name: !!python/object/apply:os.system ['echo hi']\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        scenario.load(p)


def test_bundled_scenarios_validate():
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    assert len(files) >= 6
    for f in files:
        scenario.load(f)


def test_to_problem_units_and_directions():
    sc = scenario.validate_mapping(deep_update(GOOD, {"model": {"epsilon": None, "accel_mm_s2": 0.0593}}))
    # solar gravity at 1 AU is mu/AU^2 = 5.930e-3 m/s^2, so 0.0593 mm/s^2 is eps ~ 0.01
    assert sc.epsilon == pytest.approx(0.0593e-3 / (1.32712440018e20 / 149597870700.0 ** 2), rel=1e-12)
    prob = sc.to_problem()
    d = prob.arcs[0].direction
    assert (d.eta, d.zeta, d.xi) == pytest.approx((math.cos(math.radians(30)), math.sin(math.radians(30)), 0))
    assert prob.phi_end == pytest.approx(4 * math.pi)
    # u0 = f(1 + e cos omega), du0 = f e sin omega, k0 = f (contract conventions)
    w = math.radians(20)
    assert (prob.initial.u, prob.initial.du, prob.initial.k) == pytest.approx(
        (1 + 0.1 * math.cos(w), 0.1 * math.sin(w), 1.0))


def test_components_are_normalised_and_arcs_resolved():
    sc = scenario.validate_mapping(deep_update(GOOD, {
        "thrust": {"angle_deg": None, "arcs": [
            {"components": {"eta": 3, "zeta": 4}, "revs": 1.0},
            {"coast": True, "phi": 1.0},
            {"angle_deg": 10, "elevation_deg": 5, "revs": 0.5}]},
        "propagate": {"revs": None}}))
    prob = sc.to_problem()
    a0, a1, a2 = prob.arcs
    assert (a0.direction.eta, a0.direction.zeta) == pytest.approx((0.6, 0.8))
    assert a1.coast and a1.phi_len == 1.0
    assert a2.direction.xi == pytest.approx(math.sin(math.radians(5)))
    assert prob.phi_end == pytest.approx(2 * math.pi * 1.5 + 1.0)


def test_state_initial_round_trip():
    sc = scenario.validate_mapping(deep_update(GOOD, {"initial": {"elements": None,
                                                                  "state": {"r": 1.2, "vr": 0.1, "vt": 0.9}}}))
    st = sc.to_problem().initial
    from astral.core.elements import physical_from_state
    assert physical_from_state(st.u, st.du, st.k) == pytest.approx((1.2, 0.1, 0.9))


@pytest.mark.parametrize("change,key,fragment", [
    ({"departure": {"body": "earth", "date": "1850-01-01"}, "initial": None}, "departure.date",
     "outside the planet ephemeris"),
    ({"model": {"epsilon": None, "accel_mm_s2": 1000.0}}, "model.accel_mm_s2", "times the Sun's gravity"),
    ({"target": {"orbit": {"p": float("inf")}}}, "target.orbit.p", "finite"),
    ({"target": {"radius": 1.5, "max_days": 1e9}}, "target.max_days", "less than or equal"),
    ({"model": {"epsilon": None}, "spacecraft": {"mass_kg": 1000, "thrust_n": float("inf"), "isp_s": 3000}},
     "spacecraft.thrust_n", "finite"),
])
def test_more_bad_values(tmp_path, change, key, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(deep_update(GOOD, change)))
    with pytest.raises(ScenarioError) as info:
        scenario.load(path)
    assert any(k == key and fragment in m for k, m in info.value.problems), info.value.format()


def test_impossible_date_is_bad_input_not_a_crash(tmp_path):
    p = tmp_path / "d.yaml"
    p.write_text("name: x\nmodel: {alpha: 1, epsilon: 0.01}\nthrust: {angle_deg: 0}\n"
                 "departure: {body: earth, date: 2030-13-01}\npropagate: {revs: 1}\n")
    with pytest.raises(ScenarioError, match=r"departure\.date: '2030-13-01' at line 4.*not a valid date"):
        scenario.load(p)


def test_points_option_validated():
    from click.testing import CliRunner
    from astral.cli import main
    f8 = str(ROOT / "scenarios" / "thesis-fig8.yaml")
    for bad in ("-3", "0", "1"):
        res = CliRunner().invoke(main, ["propagate", f8, "--points", bad])
        assert res.exit_code == 2 and "--points" in res.output


def test_spacecraft_dry_mass_validated():
    bad = deep_update(GOOD, {"model": {"epsilon": None},
                             "spacecraft": {"mass_kg": 1000, "thrust_n": 0.2, "isp_s": 3000, "dry_mass_kg": 1200}})
    with pytest.raises(ScenarioError, match="dry_mass_kg .* must be below mass_kg"):
        scenario.validate_mapping(bad)
    ok = deep_update(bad, {"spacecraft": {"dry_mass_kg": 700}})
    assert scenario.validate_mapping(ok).to_problem().spacecraft.dry_mass_kg == 700
