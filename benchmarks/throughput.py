"""Wall-clock cost of TTT-MC against MVP: the same CPU preset, run side by side, at equal environment steps.

Each repeat trains ``method=mvp`` and then ``method=ttt`` for the same number of iterations (a multiple of the
TTT period K, so every TTT run includes its updates), alternating so that machine load hits both alike.
Timings are the training loop's own wall time (model and environment start-up excluded).

    python benchmarks/throughput.py [--iterations 20] [--repeats 2] [overrides ...]

Last line: ``ttt_over_mvp_wall_ratio=<number>``. The original paper reports TTT costing about 3x MVP.
"""

from __future__ import annotations

import argparse
import tempfile

from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.training import train


def run(method: str, iterations: int, overrides: list[str]) -> tuple[int, float]:
    """Frames and loop wall time of one short training run."""
    with initialize_config_dir(str(config_dir()), version_base=None):
        cfg = compose(
            "config",
            overrides=[f"method={method}", f"scale.iterations={iterations}", "progress=false", *overrides],
        )
    with tempfile.TemporaryDirectory() as run_dir:
        rows = train(cfg, run_dir)
    return rows[-1]["frames"], rows[-1]["wall_time_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=20, help="iterations per run (TTT period K=20)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides applied to both methods")
    args = parser.parse_args()

    totals = {"mvp": [0, 0.0], "ttt": [0, 0.0]}
    print(f"{'repeat':>6} {'method':>6} {'frames':>8} {'wall_s':>8} {'steps/s':>8}")
    for repeat in range(args.repeats):
        for method in ("mvp", "ttt"):
            frames, wall = run(method, args.iterations, args.overrides)
            totals[method][0] += frames
            totals[method][1] += wall
            print(f"{repeat:>6} {method:>6} {frames:>8} {wall:>8.1f} {frames / wall:>8.1f}")
    for method, (frames, wall) in totals.items():
        print(f"{method}_steps_per_s={frames / wall:.1f}")
    print(f"ttt_over_mvp_wall_ratio={totals['ttt'][1] / totals['mvp'][1]:.3f}")


if __name__ == "__main__":
    main()
