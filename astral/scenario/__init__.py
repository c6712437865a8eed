"""Scenario files: YAML -> a validated Scenario (validated once) -> the nondimensional
Problem, and scan scenarios -> per-case scenarios.

* `schema`: the pydantic models and the constant tables (bodies, methods, objectives);
* `loader`: reading YAML, every problem reported with file and key path (ScenarioError);
* `convert`: Scenario -> Problem, the one unit boundary;
* `expand`: scan.departure x scan.grid x scan.zip -> Case list with stable ids.
"""
from ..errors import ScenarioError
from .convert import Scenario
from .loader import load, read_yaml, validate_mapping
from .schema import BODIES, METHODS, OBJECTIVES

__all__ = ["BODIES", "METHODS", "OBJECTIVES", "Scenario", "ScenarioError", "load", "read_yaml",
           "validate_mapping"]
