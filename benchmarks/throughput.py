"""Env steps/s of the pixel loop on the CPU preset, and the wall-clock cost of TTT-MC against MVP.

Each repeat trains ``method=mvp`` and then ``method=ttt`` for the same number of iterations (every TTT run includes
a TTT round, see below), alternating so that machine load hits both alike; then
``method=ttt`` once more at 112 px. Timings are the training loop's own wall time (start-up excluded). For
TTT at 64 px it prints each stage's time per iteration in the loop next to the same stage measured alone.

    python benchmarks/throughput.py [--full] [--iterations 8] [--repeats 1] [overrides ...]

By default each run trains 8 iterations, one repeat (a few minutes on 2 cores, fp32-only CPUs included); ``--full``
trains 20 iterations, two repeats. A TTT run shorter than the TTT period K (or not a multiple of it) adapts once, at
its last iteration (``method.ttt.every_k`` = its iterations), and that round's time is counted at the config's K
(amortised over K iterations), so the figures stand for the loop at the config's K either way.

The table's third column is the encoder's arithmetic floor: its matrix products at this machine's matmul peak; a line
under it gives the same matrix products timed alone at the loop's shapes (the rest of the encoder's time alone is its
other ops).
Prints ``ttt_steps_per_s_64=`` and ``ttt_steps_per_s_112=`` (targets on 2 cores: >= 1,000 and >= 500), then
``ttt_steps_per_s_64_ceiling=``: the rate if each stage took its time measured alone and the encoder its floor (each
stage alone keeps both cores busy, so they cannot overlap into less), ``ttt_over_ceiling_64=`` (the loop's share of
that ceiling; goal >= 0.85) and ``ttt_over_ceiling_64_kernel_bound=`` (the share the loop would reach with every
stage at its alone time and the encoder at its matrix products' time alone: the most this CPU's matmul kernels
allow at the loop's shapes); the last line is
``ttt_over_mvp_wall_ratio=<number>`` (target <= 1.15; the original paper reports TTT costing about 3x).
"""

from __future__ import annotations

import argparse

from stages import (
    compose_config,
    encoder_floor,
    encoder_matmuls_alone,
    load_note,
    print_stage_table,
    stages_alone,
    timed_run,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="today's length: 20 iterations, 2 repeats")
    parser.add_argument("--iterations", type=int, help="iterations per run (default 8; --full: 20, the TTT period K)")
    parser.add_argument("--repeats", type=int, help="alternated mvp/ttt repeats (default 1; --full: 2)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides applied to every run")
    args = parser.parse_args()
    args.iterations = args.iterations or (20 if args.full else 8)
    args.repeats = args.repeats or (2 if args.full else 1)

    print(load_note())
    totals = {"mvp": [0, 0.0], "ttt": [0, 0.0]}
    stages = []
    print(f"{'repeat':>6} {'method':>6} {'px':>4} {'frames':>8} {'wall_s':>8} {'steps/s':>8}")

    def run(method: str, image_size: int, repeat: int) -> tuple[int, float, dict]:
        overrides = [f"method={method}", f"scale.iterations={args.iterations}", f"scale.image_size={image_size}"]
        cfg = compose_config([*overrides, *args.overrides])
        ttt = cfg.method.ttt
        every_k = ttt.every_k if ttt is not None and ttt.enabled else None
        if every_k is not None and args.iterations % every_k:
            cfg = compose_config([*overrides, *args.overrides, f"method.ttt.every_k={args.iterations}"])
        rows, in_loop = timed_run(cfg)
        if every_k is not None:
            at_k = in_loop["TTT"] * cfg.method.ttt.every_k / every_k  # one round per K iterations
            in_loop["wall"] += at_k - in_loop["TTT"]
            in_loop["TTT"] = at_k
        frames, wall = rows[-1]["frames"], in_loop["wall"] * len(rows)
        print(f"{repeat:>6} {method:>6} {image_size:>4} {frames:>8} {wall:>8.1f} {frames / wall:>8.1f}")
        return frames, wall, in_loop

    for repeat in range(args.repeats):
        for method in ("mvp", "ttt"):
            frames, wall, in_loop = run(method, 64, repeat)
            totals[method][0] += frames
            totals[method][1] += wall
            if method == "ttt":
                stages.append(in_loop)
    frames_112, wall_112, _ = run("ttt", 112, 0)

    cfg = compose_config(["method=ttt", "scale.image_size=64", *args.overrides])
    mean = {key: sum(s[key] for s in stages) / len(stages) for key in stages[0]}
    alone = stages_alone(cfg)
    floor = {"encoder": encoder_floor(cfg)}
    print_stage_table("ttt at 64 px", mean, alone, floor)
    matmuls = encoder_matmuls_alone(cfg)
    print(f"  of the encoder alone, its matrix products alone (the loop's shapes): {matmuls:.3f}")
    # Every stage alone already keeps both cores busy, so the stages cannot overlap into less than their sum; the env's
    # reward and observation work has no separate measurement, so its time in the loop stands in.
    best_iteration = sum({**alone, "env (reward, obs)": mean["env (reward, obs)"], **floor}.values())
    frames_per_iteration = cfg.scale.num_envs * cfg.scale.horizon
    print(load_note())
    for method, (frames, wall) in totals.items():
        print(f"{method}_steps_per_s={frames / wall:.1f}")
    ttt_64, ceiling_64 = totals["ttt"][0] / totals["ttt"][1], frames_per_iteration / best_iteration
    print(f"ttt_steps_per_s_64={ttt_64:.1f}")
    print(f"ttt_steps_per_s_64_ceiling={ceiling_64:.1f}")
    print(f"ttt_over_ceiling_64={ttt_64 / ceiling_64:.3f}")
    # the most the loop could reach with this CPU's matmul kernels: every stage at its alone time, the encoder at its
    # matrix products' time alone (every other op of it free)
    print(f"ttt_over_ceiling_64_kernel_bound={best_iteration / (best_iteration - floor['encoder'] + matmuls):.3f}")
    print(f"ttt_steps_per_s_112={frames_112 / wall_112:.1f}")
    print(f"ttt_over_mvp_wall_ratio={totals['ttt'][1] / totals['mvp'][1]:.3f}")


if __name__ == "__main__":
    main()
