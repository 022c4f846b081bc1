"""``python -m ttt_mc.report SWEEP_FOLDER``: the results report (markdown and figures) of a sweep."""

from __future__ import annotations

import argparse

from ttt_mc.experiments.report import write_report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ttt_mc.report", description=__doc__)
    parser.add_argument("sweep", help="a sweep folder (runs/<experiment>) or any folder holding run folders")
    parser.add_argument("--out", default="docs/results.md", help="the markdown file; figures go beside it")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap resamples per interval")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    args = parser.parse_args(argv)
    print(write_report(args.sweep, args.out, args.reps, args.seed))


if __name__ == "__main__":
    main()
