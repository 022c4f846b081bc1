"""Env steps per second of FrankaReach: simulation only, and simulation + wrist rendering at 64/112/224 px,
for 1 worker and for all cores. Random actions; auto-reset of finished envs included (as in a collector).

    PYTHONPATH=src python benchmarks/env_throughput.py [--full] [--num-envs 64] [--steps 10]

By default 10 timed steps per cell (sim only: 4x); ``--full``: 20.

The last line is ``render_steps_per_s_112_all_cores=<number>``. Timings are wall-clock and sensitive to other
load on the machine (the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from ttt_mc.envs import make_env  # noqa: E402

SIZES = (64, 112, 224)


def steps_per_second(num_envs: int, steps: int, workers: int, image_size: int | None) -> float:
    """Time ``steps`` batched steps (after 3 warm-up steps) with step_and_maybe_reset, as a collector does."""
    pixels = image_size is not None
    env = make_env("franka_reach", num_envs, image_size or 64, pixels=pixels, seed=0, num_workers=workers)
    try:
        td = env.reset()
        for i in range(steps + 3):
            if i == 3:
                start = time.perf_counter()
            td.set("action", env.action_spec.rand())
            _, td = env.step_and_maybe_reset(td)
        return num_envs * steps / (time.perf_counter() - start)
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--sim-envs", type=int, default=256)
    parser.add_argument("--full", action="store_true", help="today's length: 20 steps per cell")
    parser.add_argument("--steps", type=int, help="timed steps per cell (default 10; --full: 20)")
    args = parser.parse_args()
    args.steps = args.steps or (20 if args.full else 10)
    torch.set_num_threads(1)
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    print(f"FrankaReach, {args.num_envs} envs (sim-only: {args.sim_envs}), load average {load:.2f}")
    header = f"{'workers':>8} | {'sim only':>9} | " + " | ".join(f"{s:>4} px" for s in SIZES)
    print(header)
    print("-" * len(header))
    results = {}
    for workers in sorted({1, cores}):
        sim = steps_per_second(args.sim_envs, args.steps * 4, workers, None)
        row = [steps_per_second(args.num_envs, args.steps, workers, s) for s in SIZES]
        results[workers] = dict(zip(SIZES, row, strict=True))
        print(f"{workers:>8} | {sim:>9.0f} | " + " | ".join(f"{r:>7.0f}" for r in row))
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"render_steps_per_s_112_all_cores={results[cores][112]:.0f}")


if __name__ == "__main__":
    main()
