"""Seconds per iteration of the default oracle and mvp runs alone and on cores another job shares.

Three situations, alternated side by side within each repeat so that outside load hits them alike: the run alone;
the run started beside a default ``method=mvp`` run of the package (already in its training loop); the run started
beside a plain 2-thread torch matmul loop. Each measured run is ``python -m ttt_mc task=franka_reach method=<m>``
at the CPU preset, as a user starts it (so it picks its OpenMP spin from the cores free at its start,
:mod:`ttt_mc._openmp`); its time per iteration is the loop's own (``collect_s + update_s + ttt_s``, first iteration
dropped). ``--fixed-spin`` also times each situation with ``GOMP_SPINCOUNT=30000`` forced (the CLI's setting
before it chose the spin from the free cores), for a before/after comparison.

    python benchmarks/shared_cores.py [--iterations 6] [--repeats 1] [--methods oracle mvp] [--fixed-spin]

Last line: ``shared_over_alone_ratio=<worst of oracle and mvp, beside the package or the torch job>`` (goal <= 2.5;
a fair share of 2 cores is 2.0).
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from stages import load_note

SITUATIONS = ("alone", "beside package", "beside torch")
TORCH_LOOP = (
    "import torch\ntorch.set_num_threads(2)\na = torch.randn(1024, 1024)\nwhile True:\n    a = torch.tanh(a @ a / 32)\n"
)
SRC = str(Path(__file__).resolve().parents[1] / "src")


def child_env(spin: str | None) -> dict[str, str]:
    """This environment with the package's sources importable and ``GOMP_SPINCOUNT`` left to the child (or forced)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    env.pop("GOMP_SPINCOUNT", None)
    if spin is not None:
        env["GOMP_SPINCOUNT"] = spin
    return env


def package_command(method: str, iterations: int, run_dir: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "ttt_mc",
        "task=franka_reach",
        f"method={method}",
        f"scale.iterations={iterations}",
        "progress=false",
        "eval.every=0",
        f"hydra.run.dir={run_dir}",
    ]


def metric_rows(run_dir: Path) -> list[dict]:
    path = run_dir / "metrics.csv"
    if not path.exists():
        return []
    with path.open() as file:
        return list(csv.DictReader(file))


def start_background(situation: str, work: Path) -> subprocess.Popen | None:
    """The other job, already running when this returns: the package's mvp run in its training loop, or the loop."""
    if situation == "alone":
        return None
    if situation == "beside torch":
        command, run_dir = [sys.executable, "-c", TORCH_LOOP], None
    else:
        run_dir = Path(tempfile.mkdtemp(dir=work))
        command = package_command("mvp", 10_000, run_dir)
    job = subprocess.Popen(
        command, env=child_env(None), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and job.poll() is None:
        if run_dir is None:
            time.sleep(2.0)
            break
        if metric_rows(run_dir):
            break
        time.sleep(0.5)
    if job.poll() is not None:
        raise RuntimeError(f"the background job for {situation!r} stopped (exit status {job.returncode})")
    return job


def stop_background(job: subprocess.Popen | None) -> None:
    """SIGTERM to the job's process group (render workers included), SIGKILL after 60 s."""
    if job is None:
        return
    os.killpg(job.pid, signal.SIGTERM)
    try:
        job.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(job.pid, signal.SIGKILL)
        job.wait()


def seconds_per_iteration(method: str, iterations: int, spin: str | None, work: Path) -> float:
    """The measured run: the loop's mean time per iteration, the first iteration dropped."""
    run_dir = Path(tempfile.mkdtemp(dir=work))
    subprocess.run(
        package_command(method, iterations + 1, run_dir),
        env=child_env(spin),
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rows = metric_rows(run_dir)[1:]
    return sum(float(r["collect_s"]) + float(r["update_s"]) + float(r["ttt_s"]) for r in rows) / len(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=6, help="timed iterations per measured run")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--methods", nargs="+", default=["oracle", "mvp"])
    parser.add_argument(
        "--fixed-spin",
        action="store_true",
        help="also time GOMP_SPINCOUNT=30000 (the CLI before it chose the spin from the free cores)",
    )
    args = parser.parse_args()

    spins = {"chosen at start": None, **({"fixed 30000": "30000"} if args.fixed_spin else {})}
    print(load_note())
    print(f"{'repeat':>6} {'method':>6} {'spin':>15} {'situation':>15} {'s/iter':>8}")
    times: dict[tuple[str, str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for repeat in range(args.repeats):
            for method in args.methods:
                for situation in SITUATIONS:
                    job = start_background(situation, work)
                    try:
                        for spin_name, spin in spins.items():
                            seconds = seconds_per_iteration(method, args.iterations, spin, work)
                            times.setdefault((method, spin_name, situation), []).append(seconds)
                            row = f"{repeat:>6} {method:>6} {spin_name:>15} {situation:>15} {seconds:>8.3f}"
                            print(row, flush=True)
                    finally:
                        stop_background(job)
    print(load_note())
    worst = 0.0
    for method in args.methods:
        for spin_name in spins:
            mean = {s: sum(t) / len(t) for s in SITUATIONS if (t := times[method, spin_name, s])}
            ratios = {s: mean[s] / mean["alone"] for s in SITUATIONS[1:]}
            cells = ", ".join(f"{s} {mean[s]:.3f} s ({ratios.get(s, 1.0):.2f}x)" for s in SITUATIONS)
            print(f"{method} (spin {spin_name}): {cells}")
            if spins[spin_name] is None:
                worst = max(worst, *ratios.values())
    print(f"shared_over_alone_ratio={worst:.2f}")


if __name__ == "__main__":
    main()
