"""Reading a scenario file: YAML (safe, duplicate keys refused) -> a validated Scenario,
every problem reported at once with the file, the key path and what is allowed."""
from __future__ import annotations


from .checks import MAX_CASES, check_scenario
from .validate import validate_mapping
from ..yamlread import read_yaml


def load(path, max_cases=MAX_CASES):
    """Read and validate a scenario file: Scenario, or ScenarioError (all problems). Beyond
    the schema it checks what a run would refuse (astral.scenario.checks: the scan's cases,
    at most `max_cases` of them (None: no cap), and the optimize section); the scan's case
    count is `Scenario.n_cases` (None without a scan)."""
    sc = validate_mapping(read_yaml(path), path)
    sc.n_cases = check_scenario(sc, max_cases)
    return sc
