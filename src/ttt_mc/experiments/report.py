"""The results report of a sweep: markdown with figures, every number an IQM across seeds with a 95 % interval.

Sections (each skipped, with a line saying why, when the sweep has no data for it):

- Fig. 3: success rate against environment steps, one panel per task (and training-time scene variant),
  methods overlaid; the line is the interquartile mean across seeds, the band its stratified-bootstrap
  interval. The table beside it gives the final success rate of each method.
- Fig. 4 / Fig. 5: success under each distractor / each object, from the evaluations under ``RUN/eval/``,
  with and without deployment-time TTT (``adapt``).
- The shift suite (``python -m ttt_mc.shift_suite``): success and return under each test-time shift, the same way;
  where a section has several shifts, also pooled over them (the bootstrap stratified by shift).
- Table 1: wall-clock time of each method at equal environment steps (the most steps every run reached).
- Section 4.1: final success of TTT at each TTT learning rate.
"""

from __future__ import annotations

import io
import shlex
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ttt_mc._io import atomic_write_bytes
from ttt_mc.experiments.collect import no_runs_found, tidy_rows
from ttt_mc.experiments.stats import iqm, stratified_bootstrap_ci
from ttt_mc.training.summary import method_rank

DEFAULT_REPS, DEFAULT_SEED = 2000, 0  # the bootstrap's, as in conf/report.yaml
COLORS = {"oracle": "tab:gray", "mvp": "tab:blue", "ttt": "tab:red"}
ADAPT_HATCHES = ("//", "\\\\", "xx", "..", "++", "--")  # one per adapt mode of a figure (off: none)
LR_COLORS = ("tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink")
ROTATE_TICKS_ABOVE = 6  # categories in a bar panel beyond which their labels are turned
# oracle_goal references, patch-grid policies, augmented runs
VARIANT_COLORS = ("tab:green", "tab:olive", "tab:cyan", "black", "tab:purple", "tab:brown")


@dataclass
class Run:
    """One training run's identity and curves (from the tidy rows)."""

    name: str
    task: str
    method: str
    seed: object
    ttt_lr: float | None
    distractor: str | None
    object: str | None
    oracle_goal: str | None  # the reach tasks' oracle_goal reference (in_view, hidden), None: the plain oracle
    image_feature: str | None  # what a pixel policy read (cls, patch_grid); None: the cls token or no pixels
    augment: str | None  # the training-time augmentation (method.augment); None: none, or a run older than it
    frames: np.ndarray
    success: np.ndarray
    episode_return: np.ndarray  # mean return of the last finished training episodes (NaN where not logged)
    wall_time: np.ndarray
    final_eval_success: float  # the last periodic deterministic evaluation (eval_every), NaN without one

    @property
    def setting(self) -> str:
        """The panel a run belongs to: its task and any training-time scene variant."""
        variants = (("distractor", self.distractor), ("object", self.object))
        shown = [f"{key}={value}" for key, value in variants if value]
        return f"{self.task} ({', '.join(shown)})" if shown else self.task


@dataclass
class Estimate:
    """An IQM across runs with its interval and the number of runs."""

    value: float
    low: float
    high: float
    n: int

    def percent(self) -> str:
        return f"{100 * self.value:.1f} [{100 * self.low:.1f}, {100 * self.high:.1f}]"

    def plain(self, digits: int = 1) -> str:
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def estimate(scores: Iterable[float], strata: list[object] | None = None, reps: int = 2000, seed: int = 0) -> Estimate:
    values = np.asarray(list(scores), dtype=float)
    low, high = stratified_bootstrap_ci(values, strata, reps=reps, seed=seed)
    return Estimate(float(iqm(values)), float(low), float(high), len(values))


def _float(value: object) -> float:
    return float("nan") if value in ("", None) else float(value)


def _optional(value: object) -> object:
    return None if value in ("", None) else value


def load_runs(rows: list[dict]) -> list[Run]:
    by_run: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        if row["kind"] == "train":
            by_run[row["run"]].append(row)
    runs = []
    for name, train in by_run.items():
        first = train[0]
        runs.append(
            Run(
                name=name,
                task=str(first["task"]),
                method=str(first["method"]),
                seed=first["seed"],
                ttt_lr=None if _optional(first.get("ttt_lr")) is None else float(first["ttt_lr"]),
                distractor=_optional(first.get("distractor")),
                object=_optional(first.get("object")),
                oracle_goal=_optional(first.get("oracle_goal")),
                image_feature=_optional(first.get("image_feature")),
                augment=_optional(first.get("augment")),
                frames=np.array([_float(row["frames"]) for row in train]),
                success=np.array([_float(row["success_rate"]) for row in train]),
                episode_return=np.array([_float(row.get("episode_return")) for row in train]),
                wall_time=np.array([_float(row.get("wall_time_s")) for row in train]),
                final_eval_success=next(
                    (
                        _float(row["eval_success_rate"])
                        for row in reversed(train)
                        if _optional(row.get("eval_success_rate")) is not None
                    ),
                    float("nan"),
                ),
            )
        )
    return runs


def method_labels(runs: list[Run]) -> dict[str, str]:
    """Run name -> curve label: the method, with the TTT learning rate when a panel holds more than one, the
    oracle's ``oracle_goal`` reference where it has one, "patch grid" for a policy that read every patch token,
    and the training-time augmentation of a run trained with one."""
    lrs: dict[str, set] = defaultdict(set)
    for run in runs:
        if run.ttt_lr is not None:
            lrs[run.setting].add(run.ttt_lr)

    def label(run: Run) -> str:
        if run.oracle_goal:
            return f"{run.method} (goal {run.oracle_goal.replace('_', ' ')})"
        if run.image_feature == "patch_grid":
            return f"{run.method} (patch grid)"
        if run.augment not in (None, "none"):
            return f"{run.method} ({run.augment.replace('_', ' ')})"
        if run.ttt_lr is not None and len(lrs[run.setting]) > 1:
            return f"{run.method} (lr {run.ttt_lr:g})"
        return run.method

    return {run.name: label(run) for run in runs}


def _order(label: str) -> tuple[int, str]:
    method = label.split(" ")[0]
    return (method_rank(method), label)


def label_colors(labels: Iterable[str]) -> dict[str, str]:
    """One colour per curve label, the same in every figure: fixed per method, one per TTT learning rate and
    per oracle reference, patch-grid policy and augmented run."""
    colors, lr_spare, variant_spare = {}, iter(LR_COLORS), iter(VARIANT_COLORS)
    for index, label in enumerate(sorted(set(labels), key=_order)):
        if "(lr" in label:
            colors[label] = next(lr_spare, f"C{index % 10}")
        elif " (" in label:  # an oracle reference, a patch-grid policy, an augmented run
            colors[label] = next(variant_spare, f"C{index % 10}")
        else:
            colors[label] = COLORS.get(label.split(" ")[0], f"C{index % 10}")
    return colors


def grouped(runs: list[Run], key: Callable[[Run], object]) -> dict[object, list[Run]]:
    groups: dict[object, list[Run]] = defaultdict(list)
    for run in runs:
        groups[key(run)].append(run)
    return dict(sorted(groups.items(), key=lambda item: str(item[0])))


def steps_unit(largest: float) -> tuple[float, str]:
    """Millions of steps for real runs; thousands, or plain steps, for runs too short to show in millions."""
    if largest >= 1e5:
        return 1e6, "millions"
    return (1e3, "thousands") if largest >= 1e3 else (1.0, "")


def format_steps(steps: float) -> str:
    scale, unit = steps_unit(steps)
    return f"{steps / scale:.3g}" + {"millions": " M", "thousands": " k", "": ""}[unit]


def steps_axis(ax, largest: float) -> None:
    """Environment steps on the x axis in millions (short runs: thousands), with at most 5 ticks, so that
    labels never touch."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    scale, unit = steps_unit(largest)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=5, integer=scale == 1.0))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / scale:g}"))
    ax.set_xlabel(f"environment steps ({unit})" if unit else "environment steps")


def _curve_panel(ax, title: str, ylabel: str, largest_steps: float, ylim: tuple | None = None) -> None:
    """Title, labels, steps axis, grid and legend of one learning-curve panel."""
    ax.set(title=title, ylabel=ylabel, ylim=ylim)
    steps_axis(ax, largest_steps)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")


def _figure(n_panels: int, width: float = 4.2, height: float = 3.3, rows: int | None = None):
    """Panels in rows of at most four, or in exactly ``rows`` rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(4, n_panels) if rows is None else -(-n_panels // rows)
    rows = -(-n_panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.flat[n_panels:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n_panels])


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())


def _counted(n: int, noun: str) -> str:
    """``1 run``, ``6 runs``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows] + [""]


class Report:
    """Builds the markdown and its figures; each ``section_*`` appends its lines (or why it is absent)."""

    def __init__(self, sweep: Path, out: Path, reps: int, seed: int) -> None:
        self.sweep, self.out, self.reps, self.seed = sweep, out, reps, seed
        self.images = out.parent / "images" / out.stem
        rows = list(tidy_rows(sweep))
        self.runs = load_runs(rows)
        self.labels = method_labels(self.runs)
        self.colors = label_colors(self.labels.values())
        self.evals = [row for row in rows if row["kind"] == "eval"]
        self.lines: list[str] = []

    def estimate(self, scores: Iterable[float], strata: list[object] | None = None) -> Estimate:
        return estimate(scores, strata, self.reps, self.seed)

    def image(self, fig, name: str, caption: str) -> None:
        path = self.images / name
        _save(fig, path)
        self.lines += [f"![{caption}]({path.relative_to(self.out.parent).as_posix()})", ""]

    def _curves(self, runs: list[Run], values: Callable[[Run], np.ndarray]) -> Iterator[tuple[str, list[Run], tuple]]:
        """Per curve label of one panel (in method order): its runs and (steps, IQM, low, high) of ``values``
        on the shortest run's steps."""
        for label, members in sorted(
            grouped(runs, lambda run: self.labels[run.name]).items(), key=lambda item: _order(item[0])
        ):
            grid = min(members, key=lambda run: run.frames[-1]).frames
            curves = np.stack([np.interp(grid, run.frames, values(run)) for run in members])
            low, high = stratified_bootstrap_ci(curves, reps=self.reps, seed=self.seed)
            yield label, members, (grid, iqm(curves), low, high)

    def _plot(self, ax, label: str, members: list[Run], curve: tuple, factor: float = 1.0) -> None:
        grid, middle, low, high = curve
        color = self.colors[label]
        ax.plot(grid, factor * middle, color=color, label=f"{label} (n={len(members)})")
        ax.fill_between(grid, factor * low, factor * high, color=color, alpha=0.2, linewidth=0)

    def section_learning_curves(self) -> None:
        self.lines += ["## Success rate against environment steps (Fig. 3)", ""]
        panels = grouped(self.runs, lambda run: run.setting)
        with_returns = all(np.isfinite(run.episode_return).any() for run in self.runs)
        fig, axes = _figure(len(panels))
        if with_returns:
            return_fig, return_axes = _figure(len(panels))
        rows = []
        for index, (setting, runs) in enumerate(panels.items()):
            ax = axes[index]
            for label, members, curve in self._curves(runs, lambda run: run.success):
                self._plot(ax, label, members, curve, factor=100)
                grid = curve[0]
                final = self.estimate(np.interp(grid[-1], run.frames, run.success) for run in members)
                wall = self.estimate(np.interp(grid[-1], run.frames, run.wall_time) for run in members)
                row = [setting, label, str(final.n), format_steps(grid[-1]), final.percent(), wall.plain(1)]
                if with_returns:
                    returns = self.estimate(np.interp(grid[-1], run.frames, run.episode_return) for run in members)
                    row.append(returns.plain(1))
                evaluated = [run.final_eval_success for run in members if not np.isnan(run.final_eval_success)]
                rows.append([*row, self.estimate(evaluated).percent() if evaluated else "—"])
            largest = max(run.frames[-1] for run in runs)
            _curve_panel(ax, setting, "success rate (%)", largest, ylim=(-2, 102))
            if with_returns:
                return_ax = return_axes[index]
                for label, members, curve in self._curves(runs, lambda run: run.episode_return):
                    self._plot(return_ax, label, members, curve)
                _curve_panel(return_ax, setting, "episode return", largest)
        self.image(fig, "fig3_success_vs_steps.png", "success rate against environment steps")
        if with_returns:
            self.image(return_fig, "fig3_return_vs_steps.png", "episode return against environment steps")
        self.lines += [
            "Lines: interquartile mean (IQM) across seeds; bands: 95 % stratified-bootstrap interval. "
            "Success rate and episode return: the last 200 finished training episodes (the stochastic training "
            "policy).",
            "",
        ]
        header = ["task", "method", "seeds", "steps", "final success % (IQM [95 % CI])", "wall-clock s (IQM [CI])"]
        if with_returns:
            header.append("final episode return (IQM [CI])")
        if all(row[-1] == "—" for row in rows):  # no run evaluated itself during training (eval_every)
            rows = [row[:-1] for row in rows]
        else:
            header.append("last deterministic evaluation, success %")
        self.lines += _table(header, rows)
        self._aggregate()

    def _aggregate(self) -> None:
        """Final success pooled across tasks, the bootstrap stratified by task (rliable's aggregate)."""
        settings = {run.setting for run in self.runs}
        if len(settings) < 2:
            return
        rows = []
        for label, members in sorted(grouped(self.runs, lambda run: self.labels[run.name]).items()):
            final = self.estimate([run.success[-1] for run in members], [run.setting for run in members])
            rows.append([label, str(len({run.setting for run in members})), str(final.n), final.percent()])
        self.lines += ["Across tasks (bootstrap stratified by task):", ""]
        self.lines += _table(["method", "tasks", "runs", "final success % (IQM [95 % CI])"], rows)

    def section_wall_clock(self) -> None:
        self.lines += ["## Wall-clock time per method at equal steps (Table 1)", ""]
        rows = []
        for setting, runs in grouped(self.runs, lambda run: run.setting).items():
            steps = min(run.frames[-1] for run in runs)
            by_label = grouped(runs, lambda run: self.labels[run.name])
            times = {
                label: self.estimate(np.interp(steps, run.frames, run.wall_time) for run in members)
                for label, members in by_label.items()
            }
            reference = times.get("mvp")
            for label in sorted(times, key=_order):
                ratio = f"{times[label].value / reference.value:.2f}" if reference and reference.value > 0 else "—"
                rows.append([setting, format_steps(steps), label, times[label].plain(1), ratio])
        self.lines += _table(["task", "steps", "method", "wall-clock s (IQM [95 % CI])", "÷ mvp"], rows)
        self.lines += [
            "Each run's elapsed training time when it had taken that many steps (the most every run of the task "
            "reached); timings depend on the machine and on what else ran on it.",
            "",
        ]

    def section_lr_ablation(self) -> None:
        self.lines += ["## TTT learning rate (section 4.1)", ""]
        ttt_runs = [run for run in self.runs if run.ttt_lr is not None]
        panels = {
            setting: runs
            for setting, runs in grouped(ttt_runs, lambda run: run.setting).items()
            if len({run.ttt_lr for run in runs}) > 1
        }
        if not panels:
            self.lines += ["Skipped: no task in this sweep has TTT runs at more than one `method.ttt.lr`.", ""]
            return
        fig, axes = _figure(len(panels), width=3.6)
        rows = []
        for ax, (setting, runs) in zip(axes, panels.items(), strict=True):
            by_lr = grouped(runs, lambda run: run.ttt_lr)
            lrs = sorted(by_lr, key=float)
            estimates = [self.estimate(run.success[-1] for run in by_lr[lr]) for lr in lrs]
            for lr, est in zip(lrs, estimates, strict=True):
                rows.append([setting, f"{lr:g}", str(est.n), est.percent()])
            values = np.array([[e.value, e.low, e.high] for e in estimates]) * 100
            positions = np.arange(len(lrs))
            yerr = [values[:, 0] - values[:, 1], values[:, 2] - values[:, 0]]
            ax.bar(positions, values[:, 0], yerr=yerr, color=COLORS["ttt"], alpha=0.8, capsize=4)
            ax.set_xticks(positions, [f"{lr:g}" for lr in lrs])
            ax.set(title=setting, xlabel="method.ttt.lr", ylabel="final success rate (%)", ylim=(0, 102))
            ax.grid(alpha=0.3, axis="y")
        self.image(fig, "ttt_lr_ablation.png", "final success rate at each TTT learning rate")
        self.lines += _table(["task", "TTT lr", "seeds", "final success % (IQM [95 % CI])"], rows)

    def _eval_records(self) -> list[dict]:
        """Evaluations with their condition filled in: a field the evaluation left empty is the run's own."""
        runs = {run.name: run for run in self.runs}
        records = []
        for row in self.evals:
            run = runs.get(row["run"])
            if run is None or _optional(row.get("success_rate")) is None:
                continue
            records.append(
                {
                    "run": run.name,
                    "label": self.labels[run.name],
                    "task": _optional(row.get("eval_task")) or run.task,
                    "distractor": _optional(row.get("eval_distractor")) or run.distractor,
                    "object": _optional(row.get("eval_object")) or run.object,
                    "adapt": _optional(row.get("adapt")) or "off",
                    "shift": _optional(row.get("eval_shift")),
                    "success": float(row["success_rate"]),
                    "return": _float(row.get("mean_return")),
                }
            )
        return records

    @staticmethod
    def _category(record: dict, field: str) -> str | None:
        """Where ``record`` goes in the section of ``field`` (a distractor, an object, or the suite's ``shift``
        label), or None: an evaluation under some other shift is not a "none" of this one."""
        shift = record["shift"]
        if field == "shift":
            return shift
        if shift not in (None, "none") and not shift.startswith(f"{field}="):
            return None
        if record["object" if field == "distractor" else "distractor"]:
            return None
        return record[field] or "none"

    def section_shift(self, field: str, title: str, figure: str, missing: str) -> None:
        """Bars of success and of mean return under each value of ``field``, methods x adapt modes, and their table."""
        self.lines += [f"## {title}", ""]
        records = [(category, r) for r in self._eval_records() if (category := self._category(r, field))]
        if not any(category != "none" for category, _ in records):
            self.lines += [f"Skipped: {missing}", ""]
            return
        # (task, category, label, adapt) -> run -> its (success, return) under that condition
        cells: dict[tuple, dict[str, list[tuple[float, float]]]] = defaultdict(lambda: defaultdict(list))
        for category, r in records:
            cells[(r["task"], category, r["label"], r["adapt"])][r["run"]].append((r["success"], r["return"]))
        # (task, category, label, adapt) -> (runs, 2): each run's mean (success, return) under that condition
        run_means = {key: np.array([np.mean(v, axis=0) for v in per_run.values()]) for key, per_run in cells.items()}
        estimates, returns = {}, {}
        for key, means in run_means.items():
            estimates[key], returns[key] = self.estimate(means[:, 0]), self.estimate(means[:, 1])
        tasks = sorted({r["task"] for category, r in records if category != "none"})
        self.image(self.shift_figure(field, tasks, estimates, returns), figure, title)
        self.lines += [
            "Bars: IQM across seeds of each policy's evaluation success rate (top) and mean episode return "
            "(bottom), with 95 % stratified-bootstrap intervals; hatched bars adapt at deployment, one hatch per "
            "`adapt` mode.",
            "",
        ]
        rows = [
            [*key, str(est.n), est.percent(), returns[key].plain()]
            for key, est in sorted(estimates.items())
            if key[0] in tasks
        ]
        header = ["task", field, "method", "adapt", "seeds", "success % (IQM [95 % CI])", "mean return (IQM [95 % CI])"]
        self.lines += _table(header, rows)
        pooled = self._pooled_over_categories(run_means)
        if any(int(row[3]) > 1 for row in pooled):
            self.lines += [
                f"Over every {field} but none, pooled: the IQM of each run's score under each {field}, the "
                f"bootstrap drawing runs within each {field} (stratified, as rliable aggregates over tasks).",
                "",
            ]
            header = ["task", "method", "adapt", f"{field}s", "scores", "success % (IQM [95 % CI])"]
            self.lines += _table([*header, "mean return (IQM [CI])"], pooled)

    def _pooled_over_categories(self, run_means: dict[tuple, np.ndarray]) -> list[list[str]]:
        """Per (task, label, adapt): IQM and stratified interval of every (run, category) score, none left out."""
        pooled: dict[tuple, list[tuple[str, float, float]]] = defaultdict(list)
        for (task, category, label, adapt), means in run_means.items():
            if category != "none":
                pooled[(task, label, adapt)] += [(category, success, ret) for success, ret in means]
        rows = []
        for key, scores in sorted(pooled.items(), key=lambda item: (item[0][0], _order(item[0][1]), item[0][2])):
            strata = [category for category, _, _ in scores]
            success = self.estimate([value for _, value, _ in scores], strata)
            returns = self.estimate([value for _, _, value in scores], strata)
            rows.append([*key, str(len(set(strata))), str(success.n), success.percent(), returns.plain()])
        return rows

    def shift_figure(
        self, field: str, tasks: list[str], success: dict[tuple, Estimate], returns: dict[tuple, Estimate]
    ):
        """One column per task: bars of success above bars of mean return (where low success rates hide what a
        shift does, the return shows it), keyed (task, category, label, adapt)."""
        widest = max(len({key[1] for key in success if key[0] == task}) for task in tasks)
        bars = max(len({key[2:] for key in success if key[0] == task}) for task in tasks)  # per category
        rotated = widest > ROTATE_TICKS_ABOVE  # long shift labels: turned, with room below the return panels
        width = max(5.0, 0.55 * widest, 0.13 * widest * bars + 2.5)  # about 0.13 in a bar, the legend beside
        fig, axes = _figure(2 * len(tasks), width=width, height=3.6 if rotated else 2.8, rows=2)
        for column, task in enumerate(tasks):
            cells = [key[1:] for key in success if key[0] == task]
            categories = sorted({value for value, _, _ in cells}, key=lambda c: (c != "none", c))
            series = sorted(
                {(label, adapt) for _, label, adapt in cells}, key=lambda s: (_order(s[0]), s[1] != "off", s[1])
            )
            for row, (values, percent) in enumerate(((success, True), (returns, False))):
                ax = axes[row * len(tasks) + column]
                mine = {key[1:]: est for key, est in values.items() if key[0] == task}
                legend = row == 0 and column == len(tasks) - 1  # beside the last column, over no other panel
                self._bars(ax, categories, series, mine, percent=percent, legend=legend)
                if row == 0:  # the return panel below names the categories of both
                    ax.set(title=task)
                    ax.tick_params(axis="x", labelbottom=False)
                else:
                    ax.set(xlabel=field)
                    if rotated:  # each turned label ends under its own group
                        for tick in ax.get_xticklabels():
                            tick.set(rotation=40, ha="right", rotation_mode="anchor")
        return fig

    def _bars(
        self,
        ax,
        categories: list[str],
        series: list[tuple[str, str]],
        estimates: dict[tuple, Estimate],
        percent: bool,
        legend: bool,
    ):
        """Grouped bars: one group per category, one bar per (label, adapt) series, 95 % intervals as errors, a
        hatch per adapt mode (none for off); success in percent (``percent``) or mean return; the legend
        (``legend``) beside the axes."""
        width = 0.8 / len(series)
        scale = 100.0 if percent else 1.0
        adapted = [mode for mode in dict.fromkeys(adapt for _, adapt in series) if mode != "off"]
        hatches = {mode: ADAPT_HATCHES[index % len(ADAPT_HATCHES)] for index, mode in enumerate(adapted)}
        for index, (label, adapt) in enumerate(series):
            found = [estimates.get((category, label, adapt)) for category in categories]
            heights = [np.nan if est is None else scale * est.value for est in found]
            below = [0.0 if est is None else scale * (est.value - est.low) for est in found]
            above = [0.0 if est is None else scale * (est.high - est.value) for est in found]
            ax.bar(
                np.arange(len(categories)) - 0.4 + width * (index + 0.5),
                heights,
                width,
                yerr=[below, above],
                capsize=3,
                color=self.colors[label],
                hatch=hatches.get(adapt),
                edgecolor="white",
                label=f"{label}, adapt={adapt}",
            )
        ax.set_xticks(np.arange(len(categories)), categories)
        if percent:
            ax.set(ylabel="success rate (%)", ylim=(0, 102))
        else:
            ax.set(ylabel="mean episode return")
        ax.grid(alpha=0.3, axis="y")
        if legend:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))

    def command(self) -> str:
        """The command line that writes this report again: sweep and out as given, reps and seed where they are
        not the defaults."""
        arguments = [f"sweep={self.sweep}", f"out={self.out}"]
        arguments += [f"reps={self.reps}"] * (self.reps != DEFAULT_REPS)
        arguments += [f"seed={self.seed}"] * (self.seed != DEFAULT_SEED)
        return shlex.join(["python", "-m", "ttt_mc.report", *arguments])

    def write(self) -> Path:
        seeds = len({run.seed for run in self.runs})
        self.lines = [
            "# Results",
            "",
            f"Generated by `{self.command()}` from {_counted(len(self.runs), 'run')} "
            f"({_counted(seeds, 'seed')}) and {_counted(len(self.evals), 'evaluation')}. Every figure is the "
            f"interquartile mean across seeds with a 95 % stratified-bootstrap interval ({self.reps} resamples)"
            + (": with one seed, each interval is that seed's own value." if seeds == 1 else "."),
            "",
        ]
        self.section_learning_curves()
        for field, title, figure in (
            ("distractor", "Success under each distractor (Fig. 4)", "fig4_distractors.png"),
            ("object", "Success with each object (Fig. 5)", "fig5_objects.png"),
        ):
            self.section_shift(
                field,
                title,
                figure,
                f"no evaluation in this sweep varies `{field}` (`python -m ttt_mc.evaluate` with "
                f"`task.env.{field}=...`, or `python -m ttt_mc.shift_suite`, writes them into each run's `eval/`).",
            )
        self.section_shift(
            "shift",
            "Success under each test-time shift",
            "shift_suite.png",
            "no evaluation of the shift suite in this sweep (`python -m ttt_mc.shift_suite sweep=SWEEP`).",
        )
        self.section_wall_clock()
        self.section_lr_ablation()
        return atomic_write_bytes(self.out, "\n".join(self.lines).encode())


def write_report(
    sweep: str | Path, out: str | Path = "docs/results.md", reps: int = DEFAULT_REPS, seed: int = DEFAULT_SEED
) -> Path:
    """Write the markdown report of ``sweep`` to ``out`` (figures under ``OUT_DIR/images/OUT_STEM/``)."""
    report = Report(Path(sweep), Path(out), reps, seed)
    if not report.runs:
        raise no_runs_found(sweep)
    return report.write()
