"""The README's code blocks run as written, and its shown command output is the real one.

The blocks run as the documentation pages' do (``tests/test_docs.py``): the
Python blocks in order in a temporary directory, the quick ``formation-env``
commands of the shell blocks, and the ``console`` blocks' commands against
their shown output. The pages that the README's reference sections moved to
are checked there.
"""

from __future__ import annotations

from pathlib import Path

from test_docs import run_page

README = Path(__file__).parents[1] / "README.md"


def test_readme_blocks_run(tmp_path, monkeypatch):
    namespace = run_page(README, tmp_path, monkeypatch)
    assert (tmp_path / "diamond.png").exists()
    assert (tmp_path / "my_team.yaml").read_text().startswith("name: aibo-diamond")
    assert namespace["graph"].leader_name == "Gavri"
    # Shayke keeps losing Gavri: it is reassigned to Ubu.
    new = namespace["new"]
    assert new.legal and new.multigraph.names[new.target[3]] == "Ubu"
    chain = namespace["chain"]
    assert chain.legal and chain.hops[3] == 2


def test_readme_shows_the_json_of_graph(tmp_path, monkeypatch):
    # The console block of `graph --json` is checked against the real output by run_page;
    # this makes sure the README keeps one.
    assert "```console\n$ formation-env graph aibo-diamond --json\n" in README.read_text()
