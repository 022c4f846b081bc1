"""The tidy table of a sweep: training rows from metrics.csv, evaluation rows from the summaries in RUN/eval/."""

from __future__ import annotations

import csv
import json

import pytest
from omegaconf import OmegaConf

from ttt_mc.collect import main as collect_main
from ttt_mc.experiments.collect import collect, find_runs


def make_run(
    root,
    method: str,
    seed: int,
    success: list[float],
    ttt_lr: float | None = 1e-3,
    task: str = "franka_reach",
    frames_per_iteration: int = 8,
    seconds_per_iteration: float = 1.0,
    eval_every: int | None = None,
):
    """A run folder as training writes it: config.yaml and metrics.csv (frames, wall time, success rate)."""
    root.mkdir(parents=True)
    ttt = None if ttt_lr is None else {"lr": ttt_lr, "every_k": 20, "optimizer": "sgd"}
    config = {
        "seed": seed,
        "task": {"name": task, "iterations": 500, "lr_pixels": 1e-3, "lr_state": 1e-3, "env": {"distractor": None}},
        "method": {"name": method, "ttt": ttt},
        "scale": {"name": "cpu", "iterations": len(success), "num_envs": 2, "horizon": 4, "image_size": 32},
        "encoder": {"name": "vit_tiny"},
    }
    OmegaConf.save(OmegaConf.create(config), root / "config.yaml")
    with open(root / "metrics.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["iteration", "frames", "wall_time_s", "success_rate", "episode_return", "eval_success_rate"])
        for i, rate in enumerate(success):
            evaluated = eval_every is not None and (i + 1) % eval_every == 0
            seconds = seconds_per_iteration * (i + 1)
            writer.writerow(
                [i + 1, frames_per_iteration * (i + 1), seconds, rate, "nan", rate + 0.1 if evaluated else ""]
            )
    return root


def write_evaluation(run, name: str, adapt: str, rate: float, distractor: str | None = None, method: str = "ttt"):
    """An evaluation as ``python -m ttt_mc.evaluate`` writes it: ``<name>.json`` (the summary) beside
    ``<name>.csv`` (one row per episode, which collect does not read)."""
    summary = {
        "name": name,
        "task": "franka_reach",
        "method": method,
        "task_config": {"name": "franka_reach", "env": {"distractor": distractor}},
        "shift": "none" if distractor is None else f"distractor={distractor}",
        "seed": 1000,
        "adapt": {"mode": adapt, "every": 10},
        "episodes": 5,
        "success_rate": rate,
        "success_low": rate - 0.3,
        "files": [f"{name}.csv", f"{name}.json"],
    }
    (run / "eval").mkdir(exist_ok=True)
    with open(run / "eval" / f"{name}.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["episode", "env", "success", "return", "length"])
        writer.writerows([i, 0, 1, 2.0, 10] for i in range(5))
    (run / "eval" / f"{name}.json").write_text(json.dumps(summary))


def read(path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture
def sweep(tmp_path):
    ttt = make_run(tmp_path / "method=ttt,seed=0", "ttt", 0, [0.0, 0.5])
    mvp = make_run(tmp_path / "method=mvp,seed=1", "mvp", 1, [0.0, 0.25, 0.75], ttt_lr=None)
    for adapt, rate in (("off", 0.4), ("episodic", 0.6)):
        write_evaluation(ttt, f"distractor-size_adapt-{adapt}", adapt, rate, distractor="size")
    (mvp / ".hydra").mkdir()
    return tmp_path


def test_find_runs_skips_evaluation_and_hydra_folders(sweep):
    assert [run.name for run in find_runs(sweep)] == ["method=mvp,seed=1", "method=ttt,seed=0"]
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_runs(sweep / "nowhere")


def test_collect_writes_one_row_per_iteration_and_per_evaluation(sweep):
    rows = read(collect(sweep))
    train = [row for row in rows if row["kind"] == "train"]
    assert [(row["method"], row["seed"], row["iteration"]) for row in train] == [
        ("mvp", "1", "1"),
        ("mvp", "1", "2"),
        ("mvp", "1", "3"),
        ("ttt", "0", "1"),
        ("ttt", "0", "2"),
    ]
    assert {row["ttt_lr"] for row in train} == {"", "0.001"}  # mvp has no TTT learning rate
    assert all(row["episode_return"] == "" for row in train)  # NaN becomes an empty cell
    conditions = ("method", "eval_distractor", "eval_object", "adapt")
    evals = {tuple(row[key] for key in conditions): row for row in rows if row["kind"] == "eval"}
    episodic = evals[("ttt", "size", "", "episodic")]
    assert (episodic["success_rate"], episodic["success_low"], episodic["episodes"]) == ("0.6", "0.3", "5")
    assert (episodic["seed"], episodic["eval_seed"], episodic["adapt.every"]) == ("0", "1000", "10")
    assert evals[("ttt", "size", "", "off")]["eval_task"] == "franka_reach"
    assert (episodic["eval_shift"], episodic["eval"]) == ("distractor=size", "distractor-size_adapt-episodic")
    assert len(evals) == len(rows) - len(train) == 2


def test_cli_writes_where_asked(sweep, tmp_path, capsys):
    out = tmp_path / "tidy.csv"
    collect_main([f"sweep={sweep}", f"out={out}"])
    assert str(out) in capsys.readouterr().out
    assert len(read(out)) == 7


def test_an_empty_folder_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="no run folders"):
        collect(tmp_path)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "sweep is missing: expected sweep="),
        (["sweep=."], "no run folders (config.yaml + metrics.csv) below ."),
        (["sweep=.", "colour=red"], "colour: unknown setting; expected one of sweep, out"),
    ],
)
def test_cli_bad_input_is_one_line_with_status_2(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stopped:
        collect_main(args)
    err = capsys.readouterr().err
    assert stopped.value.code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert message in err and list(tmp_path.iterdir()) == []


def test_an_alignment_is_labelled_by_its_variant_and_the_settings_that_tell_alignments_apart():
    from ttt_mc.experiments.collect import adapt_label

    recolor = {"mode": "align", "align": "recolor", "align_prior": 256, "every": 10}
    assert adapt_label(recolor) == "align recolor prior 256"  # a summary older than align_reset: reset every round
    assert adapt_label({**recolor, "align_reset": "round"}) == "align recolor prior 256"
    assert adapt_label({**recolor, "align": "recolor_diagonal", "align_reset": "never"}) == (
        "align recolor_diagonal prior 256 never reset"
    )
    assert adapt_label({**recolor, "align": "gradient"}) == "align gradient"
    assert adapt_label({"mode": "episodic", "every": 10}) == "episodic" and adapt_label(None) is None
