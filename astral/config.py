"""Tunable defaults (configs/defaults.yaml): numeric tolerances and validity thresholds.

`load(path)` validates a config file (unknown keys and bad values are ScenarioError:
file, key, what is allowed) and applies it to the modules that use the values.
ASTRAL_CONFIG in the environment is applied at import, so process-pool workers see
the same settings as the parent."""
import os

DEFAULTS = {
    "numeric": {"rtol": 1e-12, "atol": 1e-12, "escape_radius": 1e4},
    "validity": {"local_eps_max_first": 0.02, "local_eps_max_second": 0.05, "local_eps_max_semi": 0.05},
}
_RANGES = {"rtol": (1e-15, 1e-3), "atol": (1e-16, 1e-3), "escape_radius": (2.0, 1e12),
           "local_eps_max_first": (0.0, 1.0), "local_eps_max_second": (0.0, 1.0),
           "local_eps_max_semi": (0.0, 1.0)}


def _apply(cfg):
    from . import numeric
    from .analytic import validity
    numeric.RTOL, numeric.ATOL = cfg["numeric"]["rtol"], cfg["numeric"]["atol"]
    numeric.ESCAPE_U = 1.0 / cfg["numeric"]["escape_radius"]
    validity.LOCAL_EPS_MAX_FIRST = cfg["validity"]["local_eps_max_first"]
    validity.LOCAL_EPS_MAX = cfg["validity"]["local_eps_max_second"]
    validity.LOCAL_EPS_MAX_SEMI = cfg["validity"]["local_eps_max_semi"]


def load(path, apply=True):
    """Read, validate and (by default) apply a config file; returns the merged dict."""
    from .scenario import ScenarioError, read_yaml
    data = read_yaml(path)
    cfg = {sec: dict(vals) for sec, vals in DEFAULTS.items()}
    problems = []
    for sec, vals in data.items():
        if sec not in DEFAULTS:
            problems.append((sec, f"unknown section; allowed: {', '.join(DEFAULTS)}"))
            continue
        if not isinstance(vals, dict):
            problems.append((sec, "must be a mapping"))
            continue
        for key, v in vals.items():
            if key not in DEFAULTS[sec]:
                problems.append((f"{sec}.{key}", f"unknown key; allowed here: {', '.join(DEFAULTS[sec])}"))
                continue
            lo, hi = _RANGES[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                problems.append((f"{sec}.{key}", f"{v!r} is not allowed; a number in [{lo:g}, {hi:g}]"))
                continue
            cfg[sec][key] = float(v)
    if problems:
        raise ScenarioError(path, problems)
    if apply:
        _apply(cfg)
        os.environ["ASTRAL_CONFIG"] = os.path.abspath(str(path))
    return cfg


def apply_env():
    """Apply ASTRAL_CONFIG if set (called when astral.cli is imported)."""
    path = os.environ.get("ASTRAL_CONFIG")
    if path:
        load(path)
