"""Every run of a sweep folder in one tidy CSV: a row per training iteration and a row per evaluation.

A run folder is any folder below the sweep that holds ``config.yaml`` and ``metrics.csv`` (what training
writes). Each row carries the run's identity (``run``: its path below the sweep) and the settings that tell
runs apart (:data:`RUN_FIELDS`, read from its typed config: task, method, seed, learning rates, scale, shift), then
its measurements:

- ``kind=train``: one row per line of ``metrics.csv`` (iteration, frames, wall time, success rate, ...);
- ``kind=eval``: one row per evaluation under ``RUN/eval/``, read from the summary ``eval/<name>.json`` that
  ``python -m ttt_mc.evaluate`` (and the shift suite) writes beside ``eval/<name>.csv`` (one row per episode):
  success rate and interval, mean return, the task config and the ``adapt`` settings it ran with. The condition
  an evaluation ran under (:data:`EVAL_FIELDS`: task, distractor, object, adapt, shift) is taken from the
  summary. Summary fields named like a run's identity (``seed``, ``method``: the evaluation's own) get an
  ``eval_`` prefix.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path

from ttt_mc._io import atomic_write_bytes
from ttt_mc.align.deployment import NEVER
from ttt_mc.assembly.config import TrainConfig, total_iterations
from ttt_mc.assembly.run_dir import CONFIG_FILE, EVAL_DIR, METRICS_FILE, RunDir
from ttt_mc.evaluation.settings import ALIGN
from ttt_mc.ttt.settings import RECOLOR_VARIANTS

TIDY_FILE = "results.csv"
# column -> the value in a run's typed config.
RUN_FIELDS: dict[str, Callable[[TrainConfig], object]] = {
    "task": lambda config: config.task.name,
    "method": lambda config: config.method.name,
    "seed": lambda config: config.seed,
    "encoder": lambda config: config.encoder.name,
    "scale": lambda config: config.scale.name,
    "num_envs": lambda config: config.scale.num_envs,
    "horizon": lambda config: config.scale.horizon,
    "image_size": lambda config: config.scale.image_size,
    "iterations": total_iterations,
    "lr_pixels": lambda config: config.task.lr_pixels,
    "lr_state": lambda config: config.task.lr_state,
    "ttt_lr": lambda config: None if config.method.ttt is None else config.method.ttt.lr,
    "ttt_every_k": lambda config: None if config.method.ttt is None else config.method.ttt.every_k,
    "ttt_optimizer": lambda config: None if config.method.ttt is None else config.method.ttt.optimizer,
    "distractor": lambda config: config.task.env.get("distractor"),
    "object": lambda config: config.task.env.get("object"),
    "oracle_goal": lambda config: config.task.env.get("oracle_goal"),
    "image_feature": lambda config: config.ppo.image_feature,
    "augment": lambda config: config.method.augment,
}
# column -> where an evaluation's summary keeps it.
EVAL_FIELDS: dict[str, str] = {
    "eval_task": "task",
    "eval_distractor": "task_config.env.distractor",
    "eval_object": "task_config.env.object",
    "adapt": "adapt.mode",
    "eval_shift": "shift",  # the scene overrides of the evaluation: "lighting=dim", "none"
}
SKIPPED_SUMMARY_KEYS = ("task_config", "task", "files")  # the full task config and the files written
SUMMARY_SUFFIX = ".json"


def adapt_label(adapt: dict | None) -> str | None:
    """The adaptation an evaluation ran with (its summary's ``adapt``): the mode, and for feature alignment its
    variant with the settings that tell alignments apart (``align recolor prior 256``, ``... never reset`` where it
    carried its statistics over the rounds; a summary older than ``align_reset`` reset at every round)."""
    if not isinstance(adapt, dict):
        return None
    if adapt.get("mode") != ALIGN:
        return adapt.get("mode")
    label = f"{ALIGN} {adapt.get('align')}"
    if adapt.get("align") in RECOLOR_VARIANTS:
        label += f" prior {adapt.get('align_prior')}"
    return label + (" never reset" if adapt.get("align_reset") == NEVER else "")


def find_runs(sweep: str | Path) -> list[Path]:
    """Run folders below ``sweep`` (or ``sweep`` itself), sorted; evaluation and Hydra folders are not runs."""
    sweep = Path(sweep)
    if not sweep.is_dir():
        raise FileNotFoundError(f"sweep folder {sweep} does not exist")
    candidates = [sweep, *(path.parent for path in sweep.rglob(METRICS_FILE))]
    return sorted(
        {
            path
            for path in candidates
            if RunDir(path).is_trained_run() and not {EVAL_DIR, ".hydra"} & set(path.relative_to(sweep).parts)
        }
    )


def _select(node: object, dotted: str) -> object:
    """``node[a][b]`` for ``a.b`` in an evaluation's summary, ``None`` when any part is absent."""
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def run_fields(run_dir: Path) -> dict[str, object]:
    """:data:`RUN_FIELDS` of one run, from its typed config."""
    config = RunDir(run_dir).train_config()
    return {column: value(config) for column, value in RUN_FIELDS.items()}


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _number(text: object) -> object:
    """A CSV cell as int or float where it is one, else unchanged (``''`` stays empty)."""
    if not isinstance(text, str) or text == "":
        return text
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _flat(mapping: dict, prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flat(value, f"{name}."))
        elif not isinstance(value, list):
            flat[name] = value
    return flat


def evaluations(run_dir: Path) -> list[dict[str, object]]:
    """One record per evaluation summary in ``run_dir/eval`` (see the module docstring for what is read)."""
    root = RunDir(run_dir).eval_dir
    identity = {"run", "kind", *RUN_FIELDS}
    records = []
    for path in sorted(root.glob(f"*{SUMMARY_SUFFIX}")):
        summary = json.loads(path.read_text())
        record: dict[str, object] = {"eval": path.stem}
        record.update({column: _select(summary, key) for column, key in EVAL_FIELDS.items()})
        record["adapt"] = adapt_label(summary.get("adapt"))
        measures = {key: value for key, value in summary.items() if key not in SKIPPED_SUMMARY_KEYS}
        for key, value in _flat(measures).items():
            if key not in EVAL_FIELDS.values():
                record[f"eval_{key}" if key in identity else key] = value
        records.append(record)
    return records


def tidy_rows(sweep: str | Path) -> Iterator[dict[str, object]]:
    """The rows of the tidy table, run by run: training iterations first, then evaluations."""
    sweep = Path(sweep)
    for run_dir in find_runs(sweep):
        identity = {"run": str(run_dir.relative_to(sweep)) or ".", **run_fields(run_dir)}
        for row in read_csv(RunDir(run_dir).metrics):
            yield {**identity, "kind": "train", **{key: _number(value) for key, value in row.items()}}
        for record in evaluations(run_dir):
            yield {**identity, "kind": "eval", **record}


def no_runs_found(sweep: str | Path) -> FileNotFoundError:
    """The error of a sweep folder that holds no run folder (collect and the report raise it)."""
    return FileNotFoundError(f"no run folders ({CONFIG_FILE} + {METRICS_FILE}) below {sweep}")


def _cell(value: object) -> object:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value


def collect(sweep: str | Path, out: str | Path | None = None) -> Path:
    """Write the tidy CSV of ``sweep`` (default ``SWEEP/results.csv``) and return its path."""
    rows = list(tidy_rows(sweep))
    if not rows:
        raise no_runs_found(sweep)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    writer.writerows({key: _cell(value) for key, value in row.items()} for row in rows)
    return atomic_write_bytes(Path(out) if out else Path(sweep) / TIDY_FILE, text.getvalue().encode())
