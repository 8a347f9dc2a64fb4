"""Fixtures shared by the tests of several packages."""

from __future__ import annotations

import dataclasses
from collections.abc import Collection

import pytest

from formation_env.presets import preset
from formation_env.scenario import Scenario


def without_reverse(scenario: Scenario, names: Collection[str]) -> Scenario:
    """``scenario`` in which the robots ``names`` cannot drive backwards.

    They get a copy of their robot type with ``reverse: false``, named
    ``<type>-forward``; the other robots keep theirs.
    """
    types = dict(scenario.robot_types)
    for name, kind in scenario.robot_types.items():
        types[f"{name}-forward"] = dataclasses.replace(kind, reverse=False)
    robots = tuple(
        dataclasses.replace(r, type=f"{r.type}-forward") if r.name in names else r
        for r in scenario.robots
    )
    return scenario.with_changes(robot_types=types, formation=robots)


@pytest.fixture(scope="session")
def forward_diamond() -> Scenario:
    """``aibo-diamond`` whose three followers (all but Gavri, the leader) cannot reverse."""
    return without_reverse(preset("aibo-diamond"), {"Ubu", "Poli", "Shayke"})
