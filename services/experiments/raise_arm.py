"""``surrogate experiment raise-arm``: raise the user's arm (seed 001, V, Fig. 6), see :mod:`.assist_run`."""

from __future__ import annotations

import sys

from services.experiments.assist_run import main as run_experiment


def main(argv: list[str] | None = None) -> int:
    return run_experiment("raise-arm", argv)


if __name__ == "__main__":
    sys.exit(main())
