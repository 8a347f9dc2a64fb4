"""``python -m formation_env.cli``: the ``formation-env`` command."""

from __future__ import annotations

import sys

from formation_env.cli import main

sys.exit(main())
