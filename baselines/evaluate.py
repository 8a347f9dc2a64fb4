r"""Re-run the thesis's experiments in simulation and write the report.

The same as ``formation-env evaluate`` (see ``formation-env evaluate --help``)::

    python baselines/evaluate.py --experiment switching --trials 15 --workers 2 --out results
"""

from __future__ import annotations

import sys

from formation_env.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
