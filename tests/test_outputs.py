"""Output files: modes honour the umask (CSV, summary, plots), names cannot escape or hide
in the output folder, and a finished scan leaves no lock file or empty parts folder."""
import datetime as dt
import os
import stat
from pathlib import Path

import pytest
import scan_worker_dummy as dummy

from astral.scan import ResultStore, ScanError, expand_cases, run_scan
from astral.scenario import ScenarioError, validate_mapping
from astral.tables import write_atomic

GOOD = {"name": "t", "model": {"alpha": 2.0, "epsilon": 0.05}, "thrust": {"angle_deg": 45},
        "initial": {"elements": {"f": 1.0, "e": 0.1, "omega_deg": 0.0}},
        "propagate": {"revs": 2, "points": 10}, "target": {"radius": 1.524}}


@pytest.fixture
def umask():
    old = os.umask(0o022)
    os.umask(old)

    def set_(mask):
        os.umask(mask)
    yield set_
    os.umask(old)


def mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077, 0o002])
def test_write_atomic_honours_umask(tmp_path, umask, mask):
    umask(mask)
    p = tmp_path / "out.csv"
    write_atomic(p, "a\n1\n")
    assert mode(p) == 0o666 & ~mask
    write_atomic(p, "a\n2\n")            # replacing keeps the rule
    assert mode(p) == 0o666 & ~mask and p.read_text() == "a\n2\n"
    assert [q.name for q in tmp_path.iterdir()] == ["out.csv"]


def test_plot_honours_umask(tmp_path, umask):
    from astral import plots
    umask(0o022)
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(1, 1))
    out = plots.save(fig, tmp_path / "p.png")
    assert mode(out) == 0o644 and out.read_bytes()[:4] == b"\x89PNG"


def test_scan_outputs_honour_umask_and_leave_no_lock_or_parts(tmp_path, umask):
    umask(0o022)
    sc = dict(GOOD, scan={"departure": {"start": dt.date(2030, 1, 1), "stop": dt.date(2030, 1, 11),
                                        "step_days": 5}, "grid": {"model.alpha": [1.4, 2.0]}})
    cases = expand_cases(sc)
    out = tmp_path / "res" / "t.csv"
    s = run_scan(cases, dummy.solve_fast, out, chunk_size=1, progress=False)
    assert s.done == len(cases) == 6
    assert sorted(p.name for p in out.parent.iterdir()) == ["t.csv", "t.summary.json"]
    assert mode(out) == 0o644 and mode(out.parent / "t.summary.json") == 0o644
    # resume takes the lock again and still leaves nothing behind
    s = run_scan(cases, dummy.solve_fast, out, resume=True, progress=False)
    assert s.skipped == 6
    assert sorted(p.name for p in out.parent.iterdir()) == ["t.csv", "t.summary.json"]


def test_lock_still_excludes_and_survives_removal(tmp_path):
    out = tmp_path / "x.csv"
    a, b = ResultStore(out, ()), ResultStore(out, ())
    a.lock()
    with pytest.raises(ScanError, match="another scan"):
        b.lock()
    a.unlock()                     # removes the lock file while holding it
    assert not (tmp_path / ".x.csv.lock").exists()
    b.lock()                       # a new lock file, taken normally
    with pytest.raises(ScanError, match="another scan"):
        a.lock()
    b.unlock()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "../up", "a/b", "", "-x y"])
def test_names_cannot_escape_or_hide(name):
    with pytest.raises(ScenarioError) as info:
        validate_mapping(dict(GOOD, name=name))
    assert any(k == "name" for k, _m in info.value.problems), info.value.format()


@pytest.mark.parametrize("name", ["a.b", "thesis-fig9-alpha1.4", "_x", "9", "a..b"])
def test_names_with_inner_dots_are_fine(name):
    assert validate_mapping(dict(GOOD, name=name)).name == name


def test_scan_cli_writes_inside_outdir(tmp_path):
    from click.testing import CliRunner

    from astral.cli import main
    p = tmp_path / "s.yaml"
    p.write_text("name: ..\nmodel: {alpha: 1.4, epsilon: 0.01}\nthrust: {angle_deg: 0}\n"
                 "target: {radius: 1.2}\noptimize: {vary: [angle_deg]}\nscan: {grid: {model.alpha: [1, 2]}}\n")
    res = CliRunner().invoke(main, ["scan", str(p), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2 and "name: '..' is not allowed" in res.output
    assert not (tmp_path / "out").exists() and not Path(tmp_path / "...csv").exists()
