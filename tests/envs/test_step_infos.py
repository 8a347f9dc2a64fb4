"""The per-agent ``infos`` of a step, field by field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_env.envs.metrics import StepMetrics, step_infos


def _metrics(n: int = 3) -> StepMetrics:
    return StepMetrics(
        position_error_m=np.array([0.0, 0.25, 0.5])[:n],
        distance_error_m=np.array([0.0, 0.125, 0.375])[:n],
        angle_error_rad=np.array([0.0, math.pi / 2, math.pi / 4])[:n],
        in_distance=np.array([True, True, False])[:n],
        in_angle=np.array([True, False, True])[:n],
        leader_offset_m=np.array([[0.0, 0.0], [-0.3, 0.3], [-0.3, -0.3]])[:n],
        connected=True,
        legal=True,
    )


def test_every_field_of_every_agent() -> None:
    team = {"team": 0}
    infos = step_infos(
        ["Gavri", "Ubu", "Shayke"],
        [(None, None), ("Gavri", "front"), ("Ubu", "left")],
        np.array([False, True, False]),
        np.array([0, 0, 7], dtype=np.int64),
        np.array([0, 1, 2], dtype=np.int64),
        np.array([0, 0, 3], dtype=np.int64),
        np.array([0, 5, 4], dtype=np.int64),
        {"Shayke": [("blind", "left")]},
        _metrics(),
        team,
    )
    assert list(infos) == ["Gavri", "Ubu", "Shayke"]
    assert infos["Shayke"] == {
        "target": "Ubu",
        "sensor": "left",
        "detected": False,
        "frames_lost": 7,
        "little_losses": 2,
        "big_losses": 3,
        "hidden_target_steps": 4,
        "faults": [("blind", "left")],
        "position_error_m": 0.5,
        "distance_error_m": 0.375,
        "angle_error_deg": pytest.approx(45.0),
        "in_distance": False,
        "in_angle": True,
        "leader_offset_m": [-0.3, -0.3],
        "team": team,
    }
    ubu = infos["Ubu"]
    assert (ubu["target"], ubu["sensor"], ubu["detected"], ubu["faults"]) == (
        "Gavri",
        "front",
        True,
        [],
    )
    assert (ubu["frames_lost"], ubu["little_losses"], ubu["big_losses"]) == (0, 1, 0)
    assert ubu["hidden_target_steps"] == 5 and type(ubu["hidden_target_steps"]) is int
    assert ubu["angle_error_deg"] == pytest.approx(90.0)
    assert (ubu["in_distance"], ubu["in_angle"], ubu["leader_offset_m"]) == (
        True,
        False,
        [-0.3, 0.3],
    )
    gavri = infos["Gavri"]
    assert (gavri["target"], gavri["sensor"], gavri["faults"]) == (None, None, [])
    assert gavri["team"] is team and ubu["team"] is team
    # plain Python values, not numpy scalars (infos go to JSON and RLlib)
    assert all(type(v) in (bool, int, float, list) for v in (ubu["detected"], ubu["frames_lost"]))
    assert type(ubu["detected"]) is bool and type(ubu["frames_lost"]) is int
    assert type(ubu["position_error_m"]) is float and type(ubu["leader_offset_m"][0]) is float


def test_columns_of_different_lengths_are_an_error() -> None:
    with pytest.raises(ValueError):
        step_infos(
            ["Gavri", "Ubu", "Shayke"],
            [(None, None), ("Gavri", "front"), ("Ubu", "left")],
            np.array([False, True]),
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=np.int64),
            {},
            _metrics(),
            {},
        )
