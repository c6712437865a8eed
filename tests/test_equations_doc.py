"""docs/equations.md lists every thesis equation the code cites, with the function citing it
(scripts/make_equations.py generates it; a stale file fails here)."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("make_equations", ROOT / "scripts" / "make_equations.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_equations_doc_is_current():
    gen = _generator()
    assert (ROOT / "docs" / "equations.md").read_text() == gen.render(), \
        "docs/equations.md is stale: run python scripts/make_equations.py"


def test_every_citing_function_is_listed():
    """Walk the package: each function/class/module citing `eq. (N)` has a row for N naming it."""
    gen = _generator()
    doc = (ROOT / "docs" / "equations.md").read_text()
    rows = {(line.split("|")[1].strip(), line.split("|")[2].strip().strip("`"))
            for line in doc.splitlines() if line.startswith("| (")}
    n_cited = 0
    for path in sorted((ROOT / "astral").rglob("*.py")):
        for name, _summary, text in gen.units(path):
            for n in gen.citations(text):
                n_cited += 1
                assert (f"({n})", name) in rows, f"{name} cites eq. ({n}) but docs/equations.md has no row"
    assert n_cited > 50          # the package does cite the thesis (the walk found the citations)


def test_citation_parser():
    gen = _generator()
    assert gen.citations("eqs. (25)-(31) and eq. (15a), eqs. (80), (81)") == {25, 26, 27, 28, 29, 30, 31, 15, 80, 81}
    assert gen.citations("docs/notes/thesis-check.md eq. 2.2") == set()
