from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import pytest

from formation_env.errors import ScenarioError
from formation_env.evaluation import figures as figures_module
from formation_env.evaluation import summarise
from formation_env.evaluation.figures import (
    _bar_data,
    _mean_offsets,
    bar_chart,
    formation_chart,
    save_figure,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ROBOTS = ["Shayke", "Ubu", "Pi"]
IDEAL = {"Shayke": (0.0, 0.0), "Ubu": (-300.0, 300.0), "Pi": (-300.0, -300.0)}


def _assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = pytest.importorskip("matplotlib.image").imread(path)
    assert image.shape[0] > 0 and image.shape[1] > 0


def _assert_no_temporaries(directory: Path) -> None:
    assert [p.name for p in directory.iterdir() if p.name.startswith(".")] == []


def _summary() -> dict[str, Any]:
    rows = [
        {"policy": policy, "big_loss": big_loss, "switches": float(v)}
        for policy, big_loss, values in (
            ("static", 4, (1, 2, 3)),
            ("static", 11, (2, 4, 6)),
            ("dynamic", 4, (4, 5, 6)),
            ("dynamic", 11, (7, 8, 9)),
        )
        for v in values
    ]
    return summarise(rows, by=("policy", "big_loss"), compare="policy", metrics=["switches"])


def _group(key: dict[str, Any], mean: float | None, low: float | None, high: float | None):
    stats = {"mean": mean, "ci_low": low, "ci_high": high, "n": 3}
    return {"key": key, "n": 3, "metrics": {"switches": stats}}


def _hand_summary() -> dict[str, Any]:
    return {
        "by": ["policy", "course"],
        "compare": "policy",
        "confidence": 0.95,
        "groups": [
            _group({"policy": "static", "course": "turns"}, 2.0, 1.0, 3.0),
            _group({"policy": "static", "course": "straight"}, 5.0, 4.0, 6.0),
            _group({"policy": "dynamic", "course": "straight"}, None, None, None),
            _group({"policy": "dynamic", "course": "turns"}, 8.0, None, None),
            _group({"policy": "fixed", "course": "straight"}, 1.0, 0.5, 1.5),
        ],
        "comparisons": [],
    }


def test_bar_data_defaults_and_order() -> None:
    summary = _summary()
    categories, hues, means, lows, highs = _bar_data(
        summary, "switches", "big_loss", "policy", None
    )
    assert categories == [4, 11]
    assert hues == ["static", "dynamic"]
    assert means == [[2.0, 4.0], [5.0, 8.0]]
    low, high = lows[0][0], highs[0][0]
    assert low is not None and high is not None
    assert low < 2.0 < high


def test_bar_data_missing_cells_and_none() -> None:
    categories, hues, means, lows, highs = _bar_data(
        _hand_summary(), "switches", "course", "policy", None
    )
    assert categories == ["turns", "straight"]
    assert hues == ["static", "dynamic", "fixed"]
    assert means == [[2.0, 5.0], [8.0, None], [None, 1.0]]
    assert lows == [[1.0, 4.0], [None, None], [None, 0.5]]
    assert highs == [[3.0, 6.0], [None, None], [None, 1.5]]


def test_bar_data_filter_drops_groups() -> None:
    categories, hues, means, _, _ = _bar_data(
        _hand_summary(), "switches", None, "policy", {"course": "turns"}
    )
    assert categories == [None]
    assert hues == ["static", "dynamic"]
    assert means == [[2.0], [8.0]]


def test_bar_data_errors() -> None:
    summary = _hand_summary()
    with pytest.raises(ScenarioError, match="filter"):
        _bar_data(summary, "switches", None, "policy", {"course": "hills"})
    with pytest.raises(ScenarioError, match="several groups share a bar"):
        _bar_data(summary, "switches", None, "policy", None)
    with pytest.raises(ScenarioError, match="nope"):
        _bar_data(summary, "switches", "nope", "policy", None)


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The matplotlib Figures the figure functions build, caught as they are saved."""
    figures: list[Any] = []

    def catch(fig: Any, path: Any) -> Path:
        figures.append(fig)
        return save_figure(fig, path)

    monkeypatch.setattr(figures_module, "save_figure", catch)
    return figures


def _bars(ax: Any) -> list[list[tuple[float, float, str]]]:
    """Per bar series: (centre x, height, colour) of each bar."""
    colors = pytest.importorskip("matplotlib.colors")
    return [
        [
            (
                round(r.get_x() + r.get_width() / 2, 9),
                r.get_height(),
                colors.to_hex(r.get_facecolor()),
            )
            for r in container.patches
        ]
        for container in ax.containers
        if hasattr(container, "patches")
    ]


def _error_bars(ax: Any) -> list[list[tuple[float, float, float]]]:
    """Per error-bar series: (x, low, high) of each bar."""
    return [
        [
            (round(seg[0][0], 9), seg[0][1], seg[1][1])
            for seg in container.lines[2][0].get_segments()
        ]
        for container in ax.containers
        if not hasattr(container, "patches")
    ]


CAPTION = "bars: means; whiskers: 95% t intervals (clipped to the metric's range); n = "


def test_percent_intervals_stop_at_100(tmp_path: Path, drawn: list[Any]) -> None:
    pytest.importorskip("matplotlib")
    values = {"static": (60.0, 90.0, 100.0), "dynamic": (99.0, 100.0, 100.0)}
    rows = [{"policy": p, "connected_pct": v} for p, vs in values.items() for v in vs]
    summary = summarise(rows, by=("policy",), metrics=("connected_pct",))
    assert summary["groups"][0]["metrics"]["connected_pct"]["ci_high"] > 100  # unclipped
    bar_chart(summary, "connected_pct", tmp_path / "c.png")
    (fig,) = drawn
    bounds = [b for series in _error_bars(fig.axes[0]) for b in series]
    assert len(bounds) == 2
    assert all(low >= 0.0 and high <= 100.0 for _, low, high in bounds)
    assert max(high for _, _, high in bounds) == 100.0


def test_bar_chart_draws_the_group_means(tmp_path: Path, drawn: list[Any]) -> None:
    pytest.importorskip("matplotlib")
    summary = _summary()
    out = bar_chart(summary, "switches", tmp_path / "switches.png", title="Switches")
    assert out == tmp_path / "switches.png"
    _assert_png(out)
    _assert_no_temporaries(tmp_path)
    (fig,) = drawn
    (ax,) = fig.axes
    # x defaults to big_loss (4, 11), hue to the compared policy: two bars 0.4 wide per category
    assert [t.get_text() for t in ax.get_xticklabels()] == ["4", "11"]
    assert list(ax.get_xticks()) == [0, 1]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        "big_loss",
        "switches",
        "Switches\n" + CAPTION + "3",
    )
    assert _bars(ax) == [
        [(-0.2, 2.0, "#1f77b4"), (0.8, 4.0, "#1f77b4")],  # static: 1-2-3 and 2-4-6
        [(0.2, 5.0, "#ff7f0e"), (1.2, 8.0, "#ff7f0e")],  # dynamic: 4-5-6 and 7-8-9
    ]
    assert all(r.get_width() == pytest.approx(0.4) for r in ax.containers[0].patches)
    legend = ax.get_legend()
    assert legend.get_title().get_text() == "policy"
    assert [t.get_text() for t in legend.get_texts()] == ["static", "dynamic"]
    # error bars at the 95% Student intervals: mean +- t(0.975, 2) * s / sqrt(3),
    # clipped at 0 (a count is never negative: static's 1-2-3 interval starts at -0.48)
    half = 4.302652729911275 / math.sqrt(3)
    expected = [[(-0.2, 2.0, 1.0), (0.8, 4.0, 2.0)], [(0.2, 5.0, 1.0), (1.2, 8.0, 1.0)]]
    found = _error_bars(ax)
    assert len(found) == 2
    for series, want in zip(found, expected, strict=True):
        assert [x for x, _, _ in series] == [x for x, _, _ in want]
        for (_, low, high), (_, mean, s) in zip(series, want, strict=True):
            assert (low, high) == pytest.approx((max(0.0, mean - half * s), mean + half * s))
    assert tuple(fig.get_size_inches()) == pytest.approx((4.9, 4.2))


def test_bar_chart_hand_summary_with_filter(tmp_path: Path, drawn: list[Any]) -> None:
    pytest.importorskip("matplotlib")
    target = tmp_path / "new" / "dir" / "bars.png"
    out = bar_chart(_hand_summary(), "switches", target, ylabel="switches (count)")
    _assert_png(out)
    out = bar_chart(_hand_summary(), "switches", tmp_path / "turns.png", filter={"course": "turns"})
    _assert_png(out)
    _assert_no_temporaries(target.parent)
    _assert_no_temporaries(tmp_path)
    full, turns = drawn
    (ax,) = full.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["turns", "straight"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("course", "switches (count)")
    assert ax.get_title() == CAPTION + "3"
    w = 0.8 / 3
    # no bar for the missing mean (dynamic, straight) nor the missing group (fixed, turns)
    assert _bars(ax) == [
        [(round(-w, 9), 2.0, "#1f77b4"), (round(1 - w, 9), 5.0, "#1f77b4")],
        [(0.0, 8.0, "#ff7f0e")],
        [(round(1 + w, 9), 1.0, "#2ca02c")],
    ]
    # and no error bar where the interval is unknown (dynamic, turns)
    assert _error_bars(ax) == [
        [(round(-w, 9), 1.0, 3.0), (round(1 - w, 9), 4.0, 6.0)],
        [(round(1 + w, 9), 0.5, 1.5)],
    ]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["static", "dynamic", "fixed"]
    (ax,) = turns.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["turns"]  # x is still the course
    assert ax.get_xlabel() == "course"
    assert _bars(ax) == [[(-0.2, 2.0, "#1f77b4")], [(0.2, 8.0, "#ff7f0e")]]


def test_bar_chart_missing_metric(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="time_in_formation") as info:
        bar_chart(_summary(), "time_in_formation", tmp_path / "x.png")
    assert info.value.field == "metric"
    assert not (tmp_path / "x.png").exists()


def _offset_row(policy: str, big_loss: int, ubu: tuple[Any, Any], pi: tuple[Any, Any]):
    return {
        "policy": policy,
        "big_loss": big_loss,
        "ubu_leader_offset_x_mm": ubu[0],
        "ubu_leader_offset_y_mm": ubu[1],
        "pi_leader_offset_x_mm": pi[0],
        "pi_leader_offset_y_mm": pi[1],
    }


def _offset_rows() -> list[dict[str, Any]]:
    return [
        _offset_row("static", 4, (-290.0, 310.0), (-310.0, -290.0)),
        _offset_row("static", 4, (-310.0, math.nan), ("", -310.0)),
        _offset_row("dynamic", 4, (-300.0, 300.0), (None, None)),
        _offset_row("static", 11, ("-280", "320"), (-320.0, -280.0)),
    ]


def test_mean_offsets() -> None:
    out = _mean_offsets(_offset_rows(), ROBOTS, ["policy", "big_loss"])
    assert list(out) == [("static", 4), ("dynamic", 4), ("static", 11)]
    static = out["static", 4]
    assert static["Ubu"] == (-300.0, 310.0)
    assert static["Pi"] == (-310.0, -300.0)
    assert all(math.isnan(v) for v in static["Shayke"])
    assert all(math.isnan(v) for v in out["dynamic", 4]["Pi"])
    assert out["static", 11]["Ubu"] == (-280.0, 320.0)
    assert list(_mean_offsets(_offset_rows(), ROBOTS, ["policy"])) == [("static",), ("dynamic",)]


def test_mean_offsets_missing_column() -> None:
    with pytest.raises(ScenarioError, match="course"):
        _mean_offsets(_offset_rows(), ROBOTS, ["course"])


def _lines(ax: Any) -> list[tuple[str, list[float], list[float]]]:
    return [(ln.get_label(), list(ln.get_xdata()), list(ln.get_ydata())) for ln in ax.get_lines()]


def test_formation_chart_draws_the_mean_places(tmp_path: Path, drawn: list[Any]) -> None:
    pytest.importorskip("matplotlib")
    target = tmp_path / "formation.png"
    out = formation_chart(_offset_rows(), ROBOTS, IDEAL, target, by=["policy"], title="Average")
    _assert_png(out)
    (fig,) = drawn
    (ax,) = fig.axes
    assert fig.get_suptitle() == "Average"
    (static, dynamic, ideal) = _lines(ax)
    # static: Ubu at the mean of (-290, 310), (-310, NaN), (-280, 320); Pi likewise, "" skipped.
    # Plotted as (-y, x) (left of the leader is left, ahead is up) and closed at the leader.
    ubu, pi = (-(-290 - 310 - 280) / -3, 315.0), (-315.0, -(290 + 310 + 280) / 3)
    assert static[0] == "policy=static"
    assert static[1] == pytest.approx([0.0, -ubu[1], -pi[1], 0.0])
    assert static[2] == pytest.approx([0.0, ubu[0], pi[0], 0.0])
    # dynamic: Pi has no place at all (NaN), Ubu exactly at its ideal place
    assert dynamic[0] == "policy=dynamic"
    assert dynamic[1][:2] == [0.0, -300.0] and dynamic[2][:2] == [0.0, -300.0]
    assert math.isnan(dynamic[1][2]) and math.isnan(dynamic[2][2])
    assert ideal == ("ideal", [-0.0, -300.0, 300.0, -0.0], [0.0, -300.0, -300.0, 0.0])
    lines = ax.get_lines()
    assert (lines[2].get_linestyle(), lines[2].get_color()) == ("--", "black")
    assert [lines[0].get_color(), lines[1].get_color()] == ["C0", "C1"]
    assert [(t.get_text(), t.xy) for t in ax.texts] == [
        ("Shayke", (-0.0, 0.0)),
        ("Ubu", (-300.0, -300.0)),
        ("Pi", (300.0, -300.0)),
    ]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (
        "right of the leader (mm)",
        "ahead of the leader (mm)",
    )
    assert ax.get_aspect() == 1.0
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "policy=static",
        "policy=dynamic",
        "ideal",
    ]


def test_formation_chart_panels(tmp_path: Path, drawn: list[Any]) -> None:
    pytest.importorskip("matplotlib")
    out = formation_chart(
        _offset_rows(), ROBOTS, IDEAL, tmp_path / "panels.png", by=["policy"], panels="big_loss"
    )
    _assert_png(out)
    _assert_no_temporaries(tmp_path)
    (fig,) = drawn
    first, second = fig.axes
    assert (first.get_title(), second.get_title()) == ("big_loss = 4", "big_loss = 11")
    assert fig.get_suptitle() == ""
    assert tuple(fig.get_size_inches()) == pytest.approx((10.4, 5.0))
    assert [label for label, _, _ in _lines(first)] == ["policy=static", "policy=dynamic", "ideal"]
    # the 11 frames panel holds its one static row only: Ubu at (-280, 320), Pi at (-320, -280)
    (static, ideal) = _lines(second)
    assert static == ("policy=static", [0.0, -320.0, 280.0, 0.0], [0.0, -280.0, -320.0, 0.0])
    assert ideal[0] == "ideal"
    # a condition column that is also the panel column is not repeated in the label
    drawn.clear()
    formation_chart(
        _offset_rows(), ROBOTS, IDEAL, tmp_path / "p2.png", by=["big_loss"], panels="big_loss"
    )
    assert [label for label, _, _ in _lines(drawn[0].axes[0])] == ["mean", "ideal"]


def test_formation_chart_errors(tmp_path: Path) -> None:
    rows = _offset_rows()
    with pytest.raises(ScenarioError, match="Pi"):
        formation_chart(rows, ROBOTS, {"Shayke": (0, 0), "Ubu": (1, 1)}, tmp_path / "a.png", by=[])
    with pytest.raises(ScenarioError, match="leader"):
        formation_chart(rows, ["Ubu", "Pi"], IDEAL, tmp_path / "a.png", by=["policy"])
    with pytest.raises(ScenarioError, match="rows"):
        formation_chart([], ROBOTS, IDEAL, tmp_path / "a.png", by=["policy"])


def test_save_figure_atomic(tmp_path: Path) -> None:
    figure = pytest.importorskip("matplotlib.figure")
    fig = figure.Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    target = tmp_path / "made" / "fig.png"
    assert save_figure(fig, target) == target
    _assert_png(target)
    target.write_bytes(b"old")
    save_figure(fig, target)
    _assert_png(target)
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "fig.not-a-format")
    assert list(tmp_path.iterdir()) == [tmp_path / "made"]
    _assert_no_temporaries(target.parent)


def test_missing_matplotlib(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ScenarioError, match="formation-env\\[viz\\]"):
        bar_chart(_summary(), "switches", tmp_path / "x.png")
    with pytest.raises(ScenarioError, match="matplotlib"):
        formation_chart(_offset_rows(), ROBOTS, IDEAL, tmp_path / "y.png", by=["policy"])
    assert list(tmp_path.iterdir()) == []
