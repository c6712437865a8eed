"""Reading a scenario file: YAML (safe, duplicate keys refused) -> a validated Scenario,
every problem reported at once with the file, the key path and what is allowed."""
from __future__ import annotations

import yaml

from ..errors import ScenarioError
from .checks import MAX_CASES, check_scenario
from .validate import validate_mapping
from .yamlread import YamlProblem, excerpt, load_text, read_text, yaml_error_text


def read_yaml(path):
    """The raw mapping of a YAML scenario file, read under the limits of
    astral.scenario.yamlread (UTF-8, size, depth, strings, aliases, keys, dates): anything
    else is a ScenarioError naming the file and the key path or line."""
    try:
        text = read_text(path)
        data = load_text(text)
    except OSError as exc:
        raise ScenarioError(path, [("", f"cannot read file: {exc.strerror or exc}")]) from None
    except YamlProblem as exc:
        raise ScenarioError(path, [(exc.key, exc.msg)]) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(path, [("", yaml_error_text(exc))]) from None
    except (ValueError, TypeError, RecursionError, MemoryError) as exc:   # last resort, no traceback
        raise ScenarioError(path, [("", f"not valid YAML: {type(exc).__name__}: "
                                        f"{excerpt(str(exc), 200)}")]) from None
    if not isinstance(data, dict):
        raise ScenarioError(path, [("", "a scenario file must be a YAML mapping (key: value)")])
    return data


def load(path, max_cases=MAX_CASES):
    """Read and validate a scenario file: Scenario, or ScenarioError (all problems). Beyond
    the schema it checks what a run would refuse (astral.scenario.checks: the scan's cases,
    at most `max_cases` of them (None: no cap), and the optimize section); the scan's case
    count is `Scenario.n_cases` (None without a scan)."""
    sc = validate_mapping(read_yaml(path), path)
    sc.n_cases = check_scenario(sc, max_cases)
    return sc
