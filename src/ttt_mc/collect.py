"""``python -m ttt_mc.collect SWEEP_FOLDER``: every run's metrics and evaluations in one tidy CSV."""

from __future__ import annotations

import argparse

from ttt_mc.experiments.collect import TIDY_FILE, collect


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ttt_mc.collect", description=__doc__)
    parser.add_argument("sweep", help="a sweep folder (runs/<experiment>) or any folder holding run folders")
    parser.add_argument("--out", help=f"where to write the CSV (default SWEEP/{TIDY_FILE})")
    args = parser.parse_args(argv)
    print(collect(args.sweep, args.out))


if __name__ == "__main__":
    main()
