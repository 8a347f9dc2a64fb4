r"""Train a learned target-reassignment policy.

The same as ``formation-env train`` (see ``formation-env train --help``)::

    python baselines/train.py --algo maskable-ppo --scenario aibo-diamond \
        --timesteps 10000 --out models
"""

from __future__ import annotations

import sys

from formation_env.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
