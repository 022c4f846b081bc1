"""Env steps/s of the state-only path (``method=oracle``) at PixMC's scale: 256 envs x 32 steps per iteration.

For each task family (Franka and Kuka Reach by default) it trains a few iterations of the real loop (physics,
policy, GAE, PPO update; no renderer, no encoder) and prints steps/s, the stage table (time per iteration in
the loop next to the same stage measured alone) and what the physics alone reaches on the same cores.

    python benchmarks/oracle_throughput.py [--full] [--iterations 3] [--threads 2] [--tasks franka_reach kuka_reach]

By default 3 timed iterations per task; ``--full``: 6.

Last line: ``oracle_paper_scale_steps_per_s=<number>`` (franka_reach, whole loop). Targets on 2 cores:
>= 10,000 for the Franka tasks and >= 6,000 for the Kuka tasks.
"""

from __future__ import annotations

import argparse

from stages import compose_config, load_note, print_stage_table, stages_alone, timed_run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="today's length: 6 timed iterations per task")
    parser.add_argument("--iterations", type=int, help="timed iterations, the first one dropped (default 3; --full: 6)")
    parser.add_argument("--threads", default="2", help="torch threads and MuJoCo threads (or 'auto')")
    parser.add_argument("--tasks", nargs="+", default=["franka_reach", "kuka_reach"])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides applied to every task")
    args = parser.parse_args()
    args.iterations = args.iterations or (6 if args.full else 3)

    print(load_note())
    results = {}
    for task in args.tasks:
        threads = args.threads if args.threads != "auto" else "null"
        cfg = compose_config(
            [
                f"task={task}",
                "method=oracle",
                "scale=paper",
                f"scale.iterations={args.iterations + 1}",
                f"scale.threads={threads}",
                f"scale.physics_threads={args.threads}",
                *args.overrides,
            ]
        )
        rows, in_loop = timed_run(cfg)
        frames_per_iteration = rows[0]["frames"]
        timed = rows[1:]
        wall = sum(r["collect_s"] + r["update_s"] + r["ttt_s"] for r in timed)
        steps_per_s = frames_per_iteration * len(timed) / wall
        alone = stages_alone(cfg)
        print_stage_table(f"{task} (oracle, {frames_per_iteration} steps per iteration)", in_loop, alone)
        physics = frames_per_iteration / alone["physics"]
        print(f"  {task}: whole loop {steps_per_s:,.0f} steps/s; physics alone {physics:,.0f} steps/s")
        results[task] = steps_per_s
    print(load_note())
    for task, value in results.items():
        print(f"{task}_oracle_steps_per_s={value:.0f}")
    print(f"oracle_paper_scale_steps_per_s={results.get('franka_reach', float('nan')):.0f}")


if __name__ == "__main__":
    main()
