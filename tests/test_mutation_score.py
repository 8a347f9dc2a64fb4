"""The mutation-score table groups mutmut's mutants by module."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / ".ci" / "mutation_score.py"


def _module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("mutation_score", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tally_groups_functions_and_methods_by_module() -> None:
    lines = [
        "    formation_env.graphs.labels.x_label__mutmut_1: killed",
        "    formation_env.graphs.labels.x_label__mutmut_2: survived",
        "    formation_env.graphs.labels.xǁTableǁapply__mutmut_3: timeout",
        "    formation_env.envs.metrics.x_step_infos__mutmut_1: no tests",
        "not a mutant line",
    ]
    counts = _module().tally(lines)
    assert set(counts) == {"formation_env.graphs.labels", "formation_env.envs.metrics"}
    labels = counts["formation_env.graphs.labels"]
    assert (labels["killed"], labels["survived"], labels["timeout"]) == (1, 1, 1)
    assert counts["formation_env.envs.metrics"]["no tests"] == 1


def _driver():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("mutation", SCRIPT.with_name("mutation.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_listed_survivors_count_as_equivalent_and_lower_the_score(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    score = _module()
    listing = tmp_path / "equivalent.txt"
    listing.write_text(
        "# comment line\n"
        "formation_env.x.x_f__mutmut_2: swaps two equal constants  # trailing comment\n"
        "formation_env.x.x_f__mutmut_3: listed but killed, so it stays killed\n"
    )
    names = score.equivalent(listing)
    assert names == {
        "formation_env.x.x_f__mutmut_2": "swaps two equal constants",
        "formation_env.x.x_f__mutmut_3": "listed but killed, so it stays killed",
    }
    lines = [
        "formation_env.x.x_f__mutmut_1: killed",
        "formation_env.x.x_f__mutmut_2: survived",
        "formation_env.x.x_f__mutmut_3: killed",
        "formation_env.x.x_f__mutmut_4: survived",
        "formation_env.x.x_f__mutmut_5: no tests",
    ]
    counts = score.tally(score.mark_equivalent(lines, names))
    c = counts["formation_env.x"]
    assert (c["killed"], c["survived"], c["equivalent"], c["no tests"]) == (2, 1, 1, 1)
    # judged on killed / (killed + survived) = 2 / 3; with the equivalent one, 2 / 4
    assert score.print_table(counts, aim=66.6) == 0
    assert score.print_table(counts, aim=66.7) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[1:] == ["2", "1", "1", "1", "66.7%", "50.0%"]
    assert out[-1] == "below 67%: formation_env.x"


def test_group_config_replaces_only_the_mutmut_table() -> None:
    import tomllib

    pyproject = (SCRIPT.parents[1] / "pyproject.toml").read_text()
    driver = _driver()
    modules, tests = driver.GROUPS["graphs"]
    patched = tomllib.loads(driver.group_config(pyproject, modules, tests))
    original = tomllib.loads(pyproject)
    assert patched["tool"]["mutmut"]["only_mutate"] == modules
    assert patched["tool"]["mutmut"]["pytest_add_cli_args_test_selection"] == tests
    assert (
        patched["tool"]["mutmut"]["pytest_add_cli_args"]
        == (original["tool"]["mutmut"]["pytest_add_cli_args"])
    )
    for key in original:
        if key != "tool":
            assert patched[key] == original[key]
    assert {k: v for k, v in patched["tool"].items() if k != "mutmut"} == {
        k: v for k, v in original["tool"].items() if k != "mutmut"
    }


def test_every_group_names_existing_modules_and_tests() -> None:
    root = SCRIPT.parents[1]
    groups = _driver().GROUPS
    mutated = [m for modules, _ in groups.values() for m in modules]
    assert len(mutated) == len(set(mutated))
    import tomllib

    configured = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["mutmut"]
    assert set(mutated) == set(configured["only_mutate"])
    for modules, tests in groups.values():
        assert all((root / m).is_file() for m in modules)
        assert all((root / t).exists() for t in tests)


def test_wilson_interval_matches_scipy() -> None:
    from scipy.stats import binomtest

    wilson = _module().wilson
    for k, n in [(0, 10), (7, 10), (10, 10), (73, 80), (1, 1)]:
        low, high = binomtest(k, n).proportion_ci(0.95, method="wilson")
        got = wilson(k, n)
        assert abs(got[0] - 100 * low) < 1e-6 and abs(got[1] - 100 * high) < 1e-6, (k, n)
    assert all(x != x for x in wilson(0, 0))


def test_sample_is_seeded_per_module_and_keeps_small_modules_whole() -> None:
    sample = _driver().sample
    big = [f"formation_env.a.x_f__mutmut_{i}" for i in range(1, 51)]
    small = [f"formation_env.b.xǁCǁm__mutmut_{i}" for i in range(1, 4)]
    names = big + small + ["not a mutant"]
    picked = sample(names, 10, 0)
    assert sorted(small) == sorted(n for n in picked if ".b." in n)
    from_big = [n for n in picked if ".a." in n]
    assert len(from_big) == len(set(from_big)) == 10 and set(from_big) <= set(big)
    # the same names in another order, the same sample; another seed, another sample
    assert sorted(sample(list(reversed(names)), 10, 0)) == sorted(picked)
    assert sorted(sample(names, 10, 1)) != sorted(picked)
    # a module's sample does not depend on the other modules
    assert [n for n in sample(big, 10, 0)] == from_big
