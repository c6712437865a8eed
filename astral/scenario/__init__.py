"""Scenario files: YAML -> a validated Scenario (validated once) -> the nondimensional
Problem, and scan scenarios -> per-case scenarios.

* `schema`: the pydantic models and the constant tables (bodies, methods, objectives);
* `loader`: reading YAML, every problem reported with file and key path (ScenarioError);
* `convert`: Scenario -> Problem, the one unit boundary;
* `expand`: scan.departure x scan.grid x scan.zip -> Case list with stable ids;
* `yamlread`: the limits a YAML file is read under (UTF-8, size, depth, aliases, keys);
* `checks`: what a run would refuse, checked on load (the scan's cases, the optimize section).
"""
from ..errors import ScenarioError
from .checks import MAX_CASES, case_count
from .convert import Scenario
from .loader import load, read_yaml, validate_mapping
from .schema import BODIES, METHODS, OBJECTIVES

__all__ = ["BODIES", "MAX_CASES", "METHODS", "OBJECTIVES", "Scenario", "ScenarioError", "case_count",
           "load", "read_yaml", "validate_mapping"]
