r"""Run one episode of the thesis's scripted controller and print its metrics.

The same as ``formation-env run`` (see ``formation-env run --help``)::

    python baselines/run_scripted.py --policy dynamic --scenario aibo-diamond \
        --course straight-6m --fault stuck-pan:Shayke:60 --message-loss 0.3 --seed 1 --json
"""

from __future__ import annotations

import sys

from formation_env.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", *sys.argv[1:]]))
