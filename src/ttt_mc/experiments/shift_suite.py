"""Every finished run of a sweep evaluated under the test-time shift suite, with and without deployment-time TTT.

For each run folder below the sweep whose checkpoint reached its last iteration, for each condition of its
task's suite (the plain scene, then each shift of ``envs.shifts.task_shifts`` one at a time: every named value,
or only the first of each option with ``shifts=first``) and for each ``adapt`` mode, ``python -m ttt_mc.evaluate``
runs in this process and writes ``RUN/eval/<condition>_adapt-<mode>.{csv,json,gif}``. An evaluation whose
summary is already there is skipped, so a suite that was stopped continues where it stopped. Runs without an
encoder (the oracle) are evaluated with ``adapt=off`` only.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ttt_mc.evaluation.cli import EvaluationError, output_name, parse_arguments
from ttt_mc.evaluation.cli import main as evaluate_main
from ttt_mc.experiments.collect import find_runs
from ttt_mc.training.run_dir import RunDir

BREADTHS = ("all", "first")
SUITE_KEYS = ("shifts", "adapt")  # the suite's own arguments; every other key=value goes to each evaluation


@dataclass(frozen=True)
class SuiteJob:
    """One evaluation of the suite: a run, a scene condition (``{}``: the run's own scene) and an adapt mode."""

    run: Path
    shift: dict[str, str]
    adapt: str

    def arguments(self, settings: Sequence[str]) -> list[str]:
        scene = [f"task.env.{key}={value}" for key, value in self.shift.items()]
        return [f"run={self.run}", f"adapt={self.adapt}", *settings, *scene]

    def summary_path(self, settings: Sequence[str]) -> Path:
        parsed, scene = parse_arguments(self.arguments(settings))
        return RunDir(self.run).eval_dir / f"{output_name(parsed, scene)}.json"


def finished_runs(sweep: Path) -> list[Path]:
    """Run folders below ``sweep`` whose checkpoint reached the run's last iteration, seed by seed (as the grid
    runs), so that a suite stopped half-way has evaluated every method on the same seeds."""
    from ttt_mc.training.config import total_iterations

    runs = []
    for run in find_runs(sweep):
        cfg = RunDir(run).load_config()
        reached = RunDir(run).iteration()
        if reached is not None and reached >= total_iterations(cfg):
            runs.append((cfg.seed, str(run), run))
    return [run for _, _, run in sorted(runs)]


def suite_jobs(sweep: Path, breadth: str, adapt_modes: Sequence[str]) -> list[SuiteJob]:
    """Every evaluation of the suite over the finished runs of ``sweep``, run by run."""
    from ttt_mc.envs.shifts import one_at_a_time, task_shifts  # here: MuJoCo loads after main() sets MUJOCO_GL
    from ttt_mc.envs.tasks import TASKS

    if breadth not in BREADTHS:
        raise EvaluationError(f"shifts={breadth!r}; expected one of {BREADTHS}")
    jobs = []
    for run in finished_runs(sweep):
        cfg = RunDir(run).load_config()
        modes = adapt_modes if cfg.method.pixels else ["off"]
        for shift in one_at_a_time(task_shifts(TASKS[cfg.task.name]), first_only=breadth == "first"):
            jobs += [SuiteJob(run, shift, mode) for mode in modes]
    return jobs


def run_suite(
    sweep: str | Path,
    breadth: str = "all",
    adapt_modes: Sequence[str] = ("off", "episodic"),
    settings: Sequence[str] = (),
) -> tuple[int, int]:
    """Run the suite's missing evaluations; returns (evaluated now, skipped because already there)."""
    sweep = Path(sweep)
    if not sweep.is_dir():
        raise EvaluationError(f"sweep folder {sweep} does not exist")
    jobs = suite_jobs(sweep, breadth, adapt_modes)
    if not jobs:
        raise EvaluationError(f"no finished runs below {sweep} (a run's checkpoint must reach its last iteration)")
    done = skipped = 0
    for index, job in enumerate(jobs, 1):
        if job.summary_path(settings).is_file():
            skipped += 1
            continue
        print(f"[{index}/{len(jobs)}] {job.run.name}: {job.shift or 'plain scene'}, adapt={job.adapt}", flush=True)
        if evaluate_main(job.arguments(settings)) != 0:
            raise EvaluationError(f"evaluation {job.arguments(settings)} failed (its message is above)")
        done += 1
    return done, skipped


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0].startswith("-") or "=" in argv[0]:
        print(
            f"usage: python -m ttt_mc.shift_suite SWEEP_FOLDER [shifts=all|first] [adapt=off,episodic] "
            f"[evaluation setting=value ...]\n\n{__doc__}"
        )
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
    options = dict(argument.partition("=")[::2] for argument in argv[1:] if argument.split("=")[0] in SUITE_KEYS)
    settings = [argument for argument in argv[1:] if argument.split("=")[0] not in SUITE_KEYS]
    try:
        done, skipped = run_suite(
            argv[0], options.get("shifts", "all"), options.get("adapt", "off,episodic").split(","), settings
        )
    except (EvaluationError, ValueError, FileNotFoundError) as error:
        print(f"ttt_mc.shift_suite: {error}", file=sys.stderr)
        return 2
    print(f"shift suite of {argv[0]}: {done} evaluations run, {skipped} already there")
    return 0
