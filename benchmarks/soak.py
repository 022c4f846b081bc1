"""Soak: 1,000 training iterations of a small preset in one process; resident memory must not creep.

    python benchmarks/soak.py                  # oracle, 16 envs x 16 steps, 1000 iterations (a few minutes)
    python benchmarks/soak.py --method ttt     # the pixel pipeline instead (32 px, TTT every 10 iterations)
    python benchmarks/soak.py --peak           # peak resident memory of one iteration at scale=cpu and scale=paper

The soak reads the resident set (this process plus its render workers) once per iteration, where the loop
writes ``metrics.csv``. Growth is measured from iteration ``--warmup`` (allocator pools, caches and lazy
imports have settled by then) to the last one; the last line is ``rss_growth_percent=<number>`` (target < 5).

``--peak`` runs one iteration of each preset in a fresh process (``method=ttt`` with TTT on that iteration,
so the reconstruction step is included) and prints its peak resident memory next to the config validator's
estimate; the last line is ``peak_rss_mb_paper=<number>``. The paper preset's iteration (8192 frames at 224
px) takes minutes on a CPU.
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import subprocess
import sys
import tempfile
import time

from hydra import compose, initialize_config_dir

from ttt_mc._paths import HYDRA_VERSION_BASE, config_dir

SOAK = {
    "oracle": [
        "method=oracle",
        "scale.num_envs=16",
        "scale.horizon=16",
        "scale.num_workers=1",
        "ppo.epochs=2",
        "ppo.minibatches=2",
    ],
    "ttt": [
        "method=ttt",
        "method.ttt.every_k=10",
        "method.ttt.steps=2",
        "method.ttt.batch_size=16",
        "scale.num_envs=4",
        "scale.horizon=8",
        "scale.image_size=32",
        "scale.num_workers=1",
        "ppo.epochs=2",
        "ppo.minibatches=2",
    ],
}


def resident_bytes(pid: int | str = "self") -> int:
    """VmRSS of one process (Linux ``/proc``)."""
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def total_resident_bytes() -> int:
    """This process and its live children (render workers)."""
    return resident_bytes() + sum(resident_bytes(child.pid) for child in multiprocessing.active_children())


def config(overrides: list[str]):
    with initialize_config_dir(str(config_dir()), version_base=HYDRA_VERSION_BASE):
        return compose("config", overrides=[*overrides, "progress=false", "scale.threads=1", "seed=0"])


def soak(method: str, iterations: int, warmup: int) -> float:
    from ttt_mc.assembly.config import validate_config
    from ttt_mc.assembly.run_dir import RunDir
    from ttt_mc.training import ppo

    samples: dict[int, int] = {}

    class SampledRunDir(RunDir):
        """The run folder, reading the resident set each time the loop writes an iteration's metrics."""

        def save_metrics(self, rows: list[dict]) -> None:
            super().save_metrics(rows)
            samples[len(rows)] = total_resident_bytes()

    ppo.RunDir = SampledRunDir
    start = total_resident_bytes()
    every = max(1, iterations // 10)
    cfg = config([*SOAK[method], f"scale.iterations={iterations}", f"scale.checkpoint_every={every}"])
    tic = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ttt_mc_soak_") as run_dir:
        ppo.train(validate_config(cfg), run_dir)
    seconds = time.perf_counter() - tic
    base, end = samples[warmup], samples[iterations]
    mib = 2**20
    print(f"method={method} iterations={iterations} frames_per_iteration={cfg.scale.num_envs * cfg.scale.horizon}")
    print(f"wall_s={seconds:.1f}")
    print(f"rss_mb_at_start={start / mib:.1f} (before the first iteration)")
    print(f"rss_mb_after_iteration_1={samples[1] / mib:.1f}")
    print(f"rss_mb_after_iteration_{warmup}={base / mib:.1f}")
    print(f"rss_mb_at_end={end / mib:.1f} (after iteration {iterations})")
    trace = " ".join(f"{i}:{samples[i] / mib:.0f}" for i in sorted(samples) if i % every == 0)
    print(f"rss_mb_by_iteration {trace}")
    growth = 100.0 * (end - base) / base
    print(f"rss_growth_percent={growth:.2f}")
    return growth


def one_iteration(scale: str) -> None:
    """Child process of ``--peak``: one iteration of ``scale`` with TTT on it; prints its peak RSS."""
    from ttt_mc.assembly.config import validate_config
    from ttt_mc.assembly.memory import estimate_memory
    from ttt_mc.training import train

    cfg = config([f"scale={scale}", "scale.iterations=1", "method=ttt", "method.ttt.every_k=1"])
    estimate = sum(estimate_memory(validate_config(cfg)).parts.values())
    with tempfile.TemporaryDirectory(prefix="ttt_mc_peak_") as run_dir:
        train(validate_config(cfg), run_dir)
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(
        f"scale={scale} peak_rss_mb={own:.0f} largest_worker_peak_rss_mb={workers:.0f}"
        f" estimate_mb={estimate / 2**20:.0f}"
    )


def peaks() -> None:
    figures = {}
    for scale in ("cpu", "paper"):
        child = subprocess.run(
            [sys.executable, __file__, "--one-iteration", scale], capture_output=True, text=True, check=False
        )
        if child.returncode:
            sys.exit(f"scale={scale} failed:\n{child.stderr[-3000:]}")
        line = child.stdout.strip().splitlines()[-1]
        print(line)
        figures[scale] = line.split("peak_rss_mb=")[1].split()[0]
    print(f"peak_rss_mb_cpu={figures['cpu']}")
    print(f"peak_rss_mb_paper={figures['paper']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", choices=sorted(SOAK), default="oracle")
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=50, help="iteration whose resident set is the baseline")
    parser.add_argument("--peak", action="store_true", help="peak RSS of one iteration at scale=cpu and scale=paper")
    parser.add_argument("--one-iteration", choices=("cpu", "paper"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one_iteration:
        one_iteration(args.one_iteration)
    elif args.peak:
        peaks()
    else:
        if not 1 <= args.warmup < args.iterations:
            parser.error(f"--warmup must be in [1, --iterations), got {args.warmup}")
        soak(args.method, args.iterations, args.warmup)


if __name__ == "__main__":
    main()
