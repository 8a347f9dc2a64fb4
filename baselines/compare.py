r"""Compare learned and scripted target reassignment on held-out seeds.

The same as ``formation-env compare`` (see ``formation-env compare --help``)::

    python baselines/compare.py --policies static,dynamic,cost,nearest,models/X \
        --scenario aibo-diamond --trials 15
"""

from __future__ import annotations

import sys

from formation_env.cli import main

if __name__ == "__main__":
    sys.exit(main(["compare", *sys.argv[1:]]))
