"""Per-robot measures against the leader (``LEADER_KEYS``) of ``EpisodeRecorder.per_robot``."""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_env
from formation_env.baselines import LEADER_KEYS, run_scripted
from formation_env.baselines.episode import EpisodeRecorder

# Formation positions in m (x ahead, y left). Ideal places relative to the leader L:
# A (-0.4, 0.3), 500 mm behind-left; B (-0.5, 0.0), straight behind; C (0.5, 0.0), ahead.
FORMATION = {"L": (1.0, 0.5), "A": (0.6, 0.8), "B": (0.5, 0.5), "C": (1.5, 0.5)}


def _info(target, offset, *, leader="L", team=None):
    return {
        "target": target,
        "position_error_m": 0.0,
        "distance_error_m": 0.0,
        "angle_error_deg": 0.0,
        "in_distance": True,
        "in_angle": True,
        "little_losses": 0,
        "big_losses": 0,
        "leader_offset_m": offset,
        "team": team if team is not None else {"connected": True, "leader": leader},
    }


def _step(offsets, targets=None, leader="L"):
    """One step's infos: ``offsets`` per robot; targets default to the leader (None for it)."""
    targets = targets or {}
    team = {"connected": True, "leader": leader}
    return {
        name: _info(targets.get(name, None if name == leader else leader), offset, team=team)
        for name, offset in offsets.items()
    }


def _per_robot(*steps, formation=FORMATION):
    recorder = EpisodeRecorder(dt=0.1, formation=formation)
    for infos in steps:
        recorder.record(infos)
    return recorder.per_robot()


def _leader(measures):
    return {key: measures[key] for key in LEADER_KEYS}


def test_leader_keys() -> None:
    assert LEADER_KEYS == (
        "leader_distance_error_mm",
        "leader_angle_error_deg",
        "leader_position_error_mm",
        "leader_offset_x_mm",
        "leader_offset_y_mm",
    )


def test_on_its_ideal_place() -> None:
    per = _per_robot(_step({"L": (0.0, 0.0), "A": (-0.4, 0.3)}))
    assert set(per) == {"A"}
    assert _leader(per["A"]) == pytest.approx(
        {
            "leader_distance_error_mm": 0.0,
            "leader_angle_error_deg": 0.0,
            "leader_position_error_mm": 0.0,
            "leader_offset_x_mm": -400.0,
            "leader_offset_y_mm": 300.0,
        },
        abs=1e-9,
    )


def test_straight_behind_along_the_line_to_the_leader() -> None:
    # 200 mm further out along the unit vector (-0.8, 0.6) from the leader.
    place = (-0.4 - 0.2 * 0.8, 0.3 + 0.2 * 0.6)
    per = _per_robot(_step({"L": (0.0, 0.0), "A": place}))
    assert per["A"]["leader_distance_error_mm"] == pytest.approx(200.0)
    assert per["A"]["leader_angle_error_deg"] == pytest.approx(0.0, abs=1e-9)
    assert per["A"]["leader_position_error_mm"] == pytest.approx(200.0)
    assert per["A"]["leader_offset_x_mm"] == pytest.approx(-560.0)
    assert per["A"]["leader_offset_y_mm"] == pytest.approx(420.0)


@pytest.mark.parametrize("side", [0.2, -0.2])
def test_displaced_sideways(side: float) -> None:
    per = _per_robot(_step({"L": (0.0, 0.0), "B": (-0.5, side)}))
    # Ideal bearing of L from B is 0 (straight ahead); now atan2(-side, 0.5).
    assert per["B"]["leader_angle_error_deg"] == pytest.approx(math.degrees(math.atan2(0.2, 0.5)))
    assert per["B"]["leader_angle_error_deg"] == pytest.approx(21.801409, abs=1e-5)
    assert per["B"]["leader_distance_error_mm"] == pytest.approx(
        1000 * (math.hypot(0.5, 0.2) - 0.5)
    )
    assert per["B"]["leader_position_error_mm"] == pytest.approx(200.0)
    assert per["B"]["leader_offset_y_mm"] == pytest.approx(1000 * side)


@pytest.mark.parametrize("side", [0.01, -0.01, 0.0, -0.0])
def test_angle_error_wraps_round_pi(side: float) -> None:
    """C's ideal place is ahead of the leader: its bearing of L is +-pi, which must wrap."""
    per = _per_robot(_step({"L": (0.0, 0.0), "C": (0.5, side)}))
    expected = math.degrees(math.atan2(abs(side), 0.5))
    assert per["C"]["leader_angle_error_deg"] == pytest.approx(expected, abs=1e-9)
    assert per["C"]["leader_angle_error_deg"] < 2.0


def test_errors_are_absolute_and_do_not_cancel() -> None:
    per = _per_robot(
        _step({"L": (0.0, 0.0), "B": (-0.5, 0.2)}),
        _step({"L": (0.0, 0.0), "B": (-0.5, -0.2)}),
    )
    assert per["B"]["leader_angle_error_deg"] == pytest.approx(math.degrees(math.atan2(0.2, 0.5)))
    assert per["B"]["leader_position_error_mm"] == pytest.approx(200.0)
    assert per["B"]["leader_offset_y_mm"] == pytest.approx(0.0, abs=1e-9)  # the mean place


def test_means_over_two_steps() -> None:
    behind = (-0.4 - 0.2 * 0.8, 0.3 + 0.2 * 0.6)
    per = _per_robot(
        _step({"L": (0.0, 0.0), "A": (-0.4, 0.3), "B": (-0.5, 0.0)}),
        _step({"L": (0.0, 0.0), "A": behind, "B": (-0.3, 0.0)}),
    )
    assert per["A"]["leader_distance_error_mm"] == pytest.approx(100.0)
    assert per["A"]["leader_position_error_mm"] == pytest.approx(100.0)
    assert per["A"]["leader_angle_error_deg"] == pytest.approx(0.0, abs=1e-9)
    assert per["A"]["leader_offset_x_mm"] == pytest.approx((-400.0 - 560.0) / 2)
    assert per["A"]["leader_offset_y_mm"] == pytest.approx((300.0 + 420.0) / 2)
    assert per["B"]["leader_distance_error_mm"] == pytest.approx(100.0)
    assert per["B"]["leader_offset_x_mm"] == pytest.approx(-400.0)
    assert per["B"]["leader_offset_y_mm"] == pytest.approx(0.0)


def test_the_leader_and_robots_that_never_followed_get_nothing() -> None:
    per = _per_robot(
        _step({"L": (0.0, 0.0), "A": (-0.4, 0.3), "B": (-0.5, 0.0)}, targets={"B": None}),
        _step({"L": (0.0, 0.0), "A": (-0.4, 0.3), "B": (-0.5, 0.0)}, targets={"B": None}),
    )
    assert set(per) == {"A"}
    assert set(LEADER_KEYS) <= set(per["A"])


def test_measured_against_whoever_leads_each_step() -> None:
    """A leads in step 2: A is measured in step 1 only, L against A in step 2."""
    per = _per_robot(
        _step({"L": (0.0, 0.0), "A": (-0.4, 0.3)}),
        _step({"L": (0.4, -0.3), "A": (0.0, 0.0)}, leader="A"),
    )
    assert set(per) == {"L", "A"}
    assert _leader(per["A"]) == pytest.approx(
        dict(zip(LEADER_KEYS, (0.0, 0.0, 0.0, -400.0, 300.0), strict=True)), abs=1e-9
    )
    assert _leader(per["L"]) == pytest.approx(
        dict(zip(LEADER_KEYS, (0.0, 0.0, 0.0, 400.0, -300.0), strict=True)), abs=1e-9
    )


def test_without_formation_or_team_leader_no_leader_keys() -> None:
    infos = _step({"L": (0.0, 0.0), "A": (-0.6, 0.3)})
    per = _per_robot(infos, formation=None)
    assert set(per) == {"A"} and not set(LEADER_KEYS) & set(per["A"])
    anonymous = {name: _info(i["target"], i["leader_offset_m"], team={"connected": True})
                 for name, i in infos.items()}  # fmt: skip
    per = _per_robot(anonymous)
    assert set(per) == {"A"} and not set(LEADER_KEYS) & set(per["A"])


@pytest.mark.parametrize(("course", "cycles"), [(None, 100), ("turns", 300)])
def test_fixed_policy_on_the_diamond(course: str | None, cycles: int) -> None:
    """Everyone follows Gavri: the measures against the leader are the edge measures.

    On ``turns`` the leader's frame rotates, so the offsets must be in its frame.
    """
    result = run_scripted("fixed", "aibo-diamond", course, max_cycles=cycles, seed=0)
    assert result.leader == "Gavri" and result.steps == cycles
    assert result.metrics["switches"] == 0 and not result.events
    env = formation_env.parallel_env("aibo-diamond")
    formation = dict(
        zip(env.possible_agents, 1000.0 * np.asarray(env.formation_positions), strict=True)
    )
    assert set(result.per_robot) == {"Ubu", "Poli", "Shayke"}
    for name, measures in result.per_robot.items():
        # every robot follows Gavri throughout: both sets of measures agree
        assert result.final_assignment[name] is not None
        assert result.final_assignment[name][0] == "Gavri"
        assert measures["leader_distance_error_mm"] == pytest.approx(measures["distance_error_mm"])
        assert measures["leader_position_error_mm"] == pytest.approx(measures["position_error_mm"])
        assert measures["leader_angle_error_deg"] == pytest.approx(measures["angle_error_deg"])
        ideal = formation[name] - formation["Gavri"]
        offset = np.array([measures["leader_offset_x_mm"], measures["leader_offset_y_mm"]])
        assert np.hypot(*(offset - ideal)) < 100.0
    ubu = result.per_robot["Ubu"]
    assert math.hypot(*(formation["Ubu"] - formation["Gavri"])) == pytest.approx(400.0, abs=1.0)
    assert 0 < ubu["leader_distance_error_mm"] < 100.0
