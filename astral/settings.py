"""Tunable settings as a value: numeric tolerances, the escape radius and the validity
thresholds (configs/defaults.yaml documents every key).

A `Settings` is frozen and passed down explicitly to whatever needs a tolerance or a
threshold (propagators, the analytic domain checks, the optimizer, the scan engine,
which ships it to its workers with the cases). Nothing here is read at import time and
no module global is ever patched: `astral --config FILE` or ASTRAL_CONFIG=FILE build one
Settings with `Settings.from_file` / `from_environment`, and the CLI passes it on.
"""
import os
from dataclasses import asdict, dataclass, replace

from .errors import ScenarioError

#: valid ranges of the config keys (section, key) -> (lo, hi)
RANGES = {("numeric", "rtol"): (1e-15, 1e-3), ("numeric", "atol"): (1e-16, 1e-3),
          ("numeric", "escape_radius"): (2.0, 1e12),
          ("validity", "local_eps_max_first"): (0.0, 1.0),
          ("validity", "local_eps_max_second"): (0.0, 1.0),
          ("validity", "local_eps_max_semi"): (0.0, 1.0)}
#: allowed values of the string keys
CHOICES = {("numeric", "integrator"): ("heyoka", "scipy")}


@dataclass(frozen=True)
class Settings:
    """Numeric tolerances (Taylor judge: rtol, heyoka's one tolerance; DOP853: rtol and
    atol), the numeric judge (integrator 'heyoka', or 'scipy' DOP853; heyoka falls back to
    scipy with a warning when it is not importable), escape radius (r0 units) and the
    largest local thrust/gravity ratio eps r^(2-alpha) at which the first-order
    (first, linear) and second-order methods are trusted."""
    rtol: float = 1e-12
    atol: float = 1e-12
    escape_radius: float = 1e4
    local_eps_max_first: float = 0.02    # first/linear: error ~ (2-11) eps, 22 eps at e0 = 0.5
    local_eps_max_second: float = 0.05   # second: error ~ (10-40) eps^2
    # semi: r and t both second order in the relative sense (t absolute O(eps) on t ~ tau/eps).
    # Measured (scripts/semi_measure.py local), alpha 2 (local ratio = eps everywhere), tau = 0.6,
    # e0 0 and 0.3, 0 and 30 deg: max |dr|/r and max |dt|/t_end = 1.3-3.5 % and 1.6-3.8 % at 0.05;
    # 3.0-7.3 % and 3.4-10.5 % at 0.08; 5.6-13.5 % and 7.3-16 % at 0.1 -> trusted up to 0.05 for r
    # AND t (second: t only up to 0.02)
    local_eps_max_semi: float = 0.05
    integrator: str = "heyoka"           # the numeric judge: heyoka (Taylor) or scipy (DOP853)

    @property
    def escape_u(self):
        """u = r0/r below which a trajectory has escaped."""
        return 1.0 / self.escape_radius

    def local_eps_max(self, method):
        """Largest local thrust/gravity ratio at which `method` is trusted."""
        if method in ("semi", "semi3"):        # semi3's errors are below semi's: the same limit
            return self.local_eps_max_semi
        return self.local_eps_max_second if method == "second" else self.local_eps_max_first

    def sections(self):
        """The settings as the nested mapping of configs/defaults.yaml."""
        d = asdict(self)
        return {"numeric": {k: d[k] for k in ("rtol", "atol", "escape_radius", "integrator")},
                "validity": {k: d[k] for k in ("local_eps_max_first", "local_eps_max_second",
                                               "local_eps_max_semi")}}

    @classmethod
    def from_mapping(cls, data, path="<config>"):
        """Settings from a nested mapping like configs/defaults.yaml; every bad key or value
        is reported at once as a ScenarioError naming the file and the key path."""
        sections = cls().sections()
        problems, values = [], {}
        if not isinstance(data, dict):
            raise ScenarioError(path, [("", "a config file must be a mapping of sections")])
        for sec, vals in data.items():
            if sec not in sections:
                problems.append((str(sec), f"unknown section; allowed: {', '.join(sections)}"))
                continue
            if not isinstance(vals, dict):
                problems.append((sec, "must be a mapping"))
                continue
            for key, v in vals.items():
                if key not in sections[sec]:
                    problems.append((f"{sec}.{key}", f"unknown key; allowed here: {', '.join(sections[sec])}"))
                    continue
                if (sec, key) in CHOICES:
                    if v not in CHOICES[(sec, key)]:
                        problems.append((f"{sec}.{key}", f"{v!r} is not allowed; one of "
                                         f"{', '.join(CHOICES[(sec, key)])}"))
                    else:
                        values[key] = v
                    continue
                lo, hi = RANGES[(sec, key)]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                    problems.append((f"{sec}.{key}", f"{v!r} is not allowed; a number in [{lo:g}, {hi:g}]"))
                    continue
                values[key] = float(v)
        if problems:
            raise ScenarioError(path, problems)
        return cls(**values)

    @classmethod
    def from_file(cls, path):
        """Read and validate a config file (YAML)."""
        from .yamlread import read_yaml
        return cls.from_mapping(read_yaml(path), path)

    def with_(self, **kw):
        return replace(self, **kw)


DEFAULT = Settings()


def from_environment(environ=None):
    """Settings of ASTRAL_CONFIG=FILE if set, else the defaults (ScenarioError if the file
    is bad). Only the CLI calls this; the library never reads the environment."""
    path = (os.environ if environ is None else environ).get("ASTRAL_CONFIG")
    return Settings.from_file(path) if path else DEFAULT
