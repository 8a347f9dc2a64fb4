"""``import formation_env`` stays light; its subpackages still work as attributes."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import inspect, pydoc, sys
import formation_env
heavy = sorted(m for m in ("pettingzoo", "pymunk", "formation_env.envs") if m in sys.modules)
assert not heavy, heavy
assert {"envs", "vector", "world", "wrappers"} <= set(dir(formation_env))
assert inspect.ismodule(formation_env.envs)
assert "FormationEnv" in dir(formation_env.envs)
text = pydoc.render_doc(formation_env.envs.FormationEnv, renderer=pydoc.plaintext)
module = pydoc.render_doc(formation_env.envs.formation_v0, renderer=pydoc.plaintext)
assert "Version History" in module
assert "check_action" in text, text[:200]
print("ok")
"""


def test_envs_is_an_attribute_after_import_formation_env_and_help_works():
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
