"""formation-env: robust multi-robot formations.

Monitoring multi-graphs, cost-optimal separation-bearing control graphs,
leader selection and dynamic control-graph switching, as the thesis *Robust
Multi-Robot Formations* describes them (see the README for the citation).

Example:
    >>> import formation_env as fe
    >>> cg = fe.control_graph(fe.monitoring_multigraph(fe.preset("aibo-diamond")))
    >>> cg.leader_name, str(cg.total_cost)
    ('Gavri', '33/10')
"""

from __future__ import annotations

import importlib
from typing import Any

from formation_env.errors import (
    FormationEnvError,
    NoLegalControlGraphError,
    ResetNeededError,
    ScenarioError,
    UnknownAgentError,
)
from formation_env.graphs import (
    ControlGraph,
    ImpossibleMonitoringTable,
    MonitoringMultigraph,
    affected_set,
    control_graph,
    enumerate_control_graphs,
    evaluate_control_graph,
    monitoring_multigraph,
    reassign_targets,
    select_leader,
    social_control_graph,
)
from formation_env.graphs.allocation import Allocation, allocate
from formation_env.presets import preset, preset_names
from formation_env.registration import register_envs
from formation_env.scenario import (
    AttributeWeights,
    CostEntry,
    Formation,
    Robot,
    RobotType,
    Scenario,
    Sensor,
    SensorTable,
)
from formation_env.scenario_io import load_scenario, save_scenario, scenario_from_dict

__version__ = "0.1.0"

register_envs()

_ENVS = ("env", "parallel_env", "raw_env")
_SUBPACKAGES = (
    "baselines",
    "calibration",
    "core",
    "envs",
    "evaluation",
    "kernels",
    "learning",
    "vector",
    "world",
    "wrappers",
)
"""Subpackages imported on first access (``formation_env.envs.FormationEnv``), not by
``import formation_env``, which stays free of pymunk and PettingZoo."""


def __getattr__(name: str) -> Any:
    """Import the PettingZoo envs (pymunk, pettingzoo) and subpackages only when first asked for."""
    if name in _ENVS:
        from formation_env import envs

        return getattr(envs, name)
    if name == "calibrate":
        from formation_env.calibration import calibrate

        return calibrate
    if name == "vector_env":
        from formation_env.vector import vector_env

        return vector_env
    if name in _SUBPACKAGES:
        return importlib.import_module(f"formation_env.{name}")
    raise AttributeError(f"module 'formation_env' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, the lazy ones included (for ``dir()``, ``help()`` and completion)."""
    return sorted({*globals(), *__all__, *_SUBPACKAGES})


__all__ = [
    "Allocation",
    "AttributeWeights",
    "ControlGraph",
    "CostEntry",
    "Formation",
    "FormationEnvError",
    "ImpossibleMonitoringTable",
    "MonitoringMultigraph",
    "NoLegalControlGraphError",
    "ResetNeededError",
    "Robot",
    "RobotType",
    "Scenario",
    "ScenarioError",
    "Sensor",
    "SensorTable",
    "UnknownAgentError",
    "__version__",
    "affected_set",
    "allocate",
    "calibrate",
    "control_graph",
    "enumerate_control_graphs",
    "env",
    "evaluate_control_graph",
    "load_scenario",
    "monitoring_multigraph",
    "parallel_env",
    "preset",
    "preset_names",
    "raw_env",
    "reassign_targets",
    "save_scenario",
    "scenario_from_dict",
    "select_leader",
    "social_control_graph",
    "vector_env",
]
