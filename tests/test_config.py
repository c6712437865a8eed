"""configs/defaults.yaml, astral.settings.Settings and `astral --config` / ASTRAL_CONFIG.

Settings are a value passed down: nothing is patched, so no test has to undo anything."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from astral.cli import main
from astral.constants import accel_unit_m_s2
from astral.problem import Direction, State, single_arc
from astral.propagate import cartesian, numeric, propagate
from astral.problem import Spacecraft
from astral.settings import DEFAULT, Settings, from_environment

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_file_equals_builtin_defaults():
    assert yaml.safe_load((ROOT / "configs" / "defaults.yaml").read_text()) == DEFAULT.sections()
    assert Settings.from_file(ROOT / "configs" / "defaults.yaml") == DEFAULT
    assert (DEFAULT.rtol, DEFAULT.atol) == (1e-12, 1e-12)
    assert DEFAULT.local_eps_max("first") == 0.02 and DEFAULT.local_eps_max("second") == 0.05


def test_config_changes_tolerance_and_thresholds(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("numeric: {rtol: 1.0e-8, atol: 1.0e-8}\nvalidity: {local_eps_max_first: 0.06}\n")
    s = Settings.from_file(p)
    assert s.rtol == 1e-8 and s.local_eps_max("first") == 0.06 and s.local_eps_max("second") == 0.05
    fig8 = str(ROOT / "scenarios" / "thesis-fig8.yaml")
    res = CliRunner().invoke(main, ["--config", str(p), "propagate", fig8, "--method", "first", "--points", "5"])
    # eps r^(2-alpha) = 0.05 <= 0.06 now: no warning about the local ratio
    assert res.exit_code == 0 and "exceeds" not in res.stderr
    res = CliRunner().invoke(main, ["propagate", fig8, "--method", "first", "--points", "5"])
    assert res.exit_code == 0 and "exceeds 0.02" in res.stderr     # the defaults again: nothing leaked
    res = CliRunner().invoke(main, ["propagate", fig8, "--method", "first", "--points", "5"],
                             env={"ASTRAL_CONFIG": str(p)})
    assert res.exit_code == 0 and "exceeds" not in res.stderr


def _escaping_problem(**kw):
    """alpha = 0, eps = 0.2 transverse: thrust/gravity grows like eps r^2 and the orbit opens."""
    return single_arc(0.0, 0.2, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 40 * np.pi, **kw)


@pytest.mark.parametrize("which", ["numeric", "cartesian", "spacecraft"])
def test_escape_radius_reaches_every_propagator(which):
    """escape_radius from the settings ends the numeric, Cartesian and spacecraft propagators
    alike (the Cartesian one used to copy the module global at import and ignore --config)."""
    prob = _escaping_problem()
    if which == "spacecraft":
        # thrust/mass = 0.2 g_sun(1 AU), Isp huge: the constant-eps model in the time domain
        prob = prob.with_(spacecraft=Spacecraft(mass_kg=1000.0, thrust_n=0.2 * accel_unit_m_s2(1.0) * 1000.0,
                                                isp_s=1e9, power_alpha=0.0))
    run = {"numeric": numeric.propagate, "cartesian": cartesian.propagate_cartesian,
           "spacecraft": propagate}[which]
    radii = []
    for esc in (5.0, 20.0):
        tr = run(prob, points=50, settings=DEFAULT.with_(escape_radius=esc))
        assert tr.status == "escape", (which, esc, tr.status, tr.message)
        radii.append(float(tr.r[-1]))
    np.testing.assert_allclose(radii, [5.0, 20.0], rtol=1e-8)


def test_broken_environment_config_does_not_break_import(tmp_path):
    """import astral reads nothing; a bad ASTRAL_CONFIG is bad input of the CLI (exit 2)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("numeric: {rtol: 2}\n")
    env = dict(os.environ, ASTRAL_CONFIG=str(bad))
    code = "import astral, astral.api, astral.optimize, astral.scan; print('imported')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "imported" in out.stdout, out.stderr
    with pytest.raises(Exception, match="numeric.rtol"):
        from_environment({"ASTRAL_CONFIG": str(bad)})
    res = CliRunner().invoke(main, ["validate", str(ROOT / "scenarios" / "thesis-fig8.yaml")],
                             env={"ASTRAL_CONFIG": str(bad)})
    assert res.exit_code == 2 and "ASTRAL_CONFIG" in res.stderr and "numeric.rtol" in res.stderr


def test_bad_config_is_bad_input(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("numeric: {rtol: 2, speed: 1}\nsolver: {}\n")
    res = CliRunner().invoke(main, ["--config", str(p), "validate", str(ROOT / "scenarios" / "thesis-fig8.yaml")])
    assert res.exit_code == 2
    assert f"{p}: numeric.rtol: 2 is not allowed" in res.stderr
    assert f"{p}: numeric.speed: unknown key" in res.stderr
    assert f"{p}: solver: unknown section" in res.stderr
