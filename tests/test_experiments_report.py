"""The results report: numbers in the markdown are the IQM/bootstrap of the runs, figures appear or are skipped."""

from __future__ import annotations

import re
import shlex

import pytest
from omegaconf import OmegaConf
from test_experiments_collect import make_run, write_evaluation

from ttt_mc._cli import typed_settings
from ttt_mc.experiments.report import Estimate, Report, format_steps, label_colors, write_report
from ttt_mc.report import ReportSettings
from ttt_mc.report import main as report_main

FRAMES = 32_768  # per iteration: a CPU-preset batch x 32


def grid(root, ttt_lrs=(1e-3,), evaluate: bool = False, eval_every: int | None = None):
    """mvp and ttt on franka_reach, 3 seeds, 20 iterations; mvp seed s ends at 0.1 s, ttt at 0.2 s (+ lr)."""
    for seed in range(3):
        mvp = make_run(
            root / f"method=mvp,seed={seed}",
            "mvp",
            seed,
            [0.1 * seed * i / 19 for i in range(20)],
            ttt_lr=None,
            frames_per_iteration=FRAMES,
            seconds_per_iteration=2.0,
            eval_every=eval_every,
        )
        for lr in ttt_lrs:
            ttt = make_run(
                root / f"method=ttt,method.ttt.lr={lr},seed={seed}",
                "ttt",
                seed,
                [(0.2 * seed + lr * 100) * i / 19 for i in range(20)],
                ttt_lr=lr,
                frames_per_iteration=FRAMES,
                seconds_per_iteration=3.0,
                eval_every=eval_every,
            )
        if evaluate:
            for run, method, base in ((mvp, "mvp", 0.3), (ttt, "ttt", 0.5)):
                for name in ("color", "size"):
                    for adapt, bonus in (("off", 0.0), ("episodic", 0.1)):
                        rate = base + bonus + 0.01 * seed
                        write_evaluation(run, f"distractor-{name}_adapt-{adapt}", adapt, rate, name, method)
                write_evaluation(run, "default_adapt-off", "off", base + 0.2, method=method)  # the unshifted task
    return root


def test_report_gives_the_iqm_and_interval_of_the_final_success(tmp_path):
    out = write_report(grid(tmp_path / "sweep"), tmp_path / "docs" / "results.md", reps=4000)
    text = out.read_text()
    assert "from 6 runs (3 seeds) and 0 evaluations." in text
    # 3 seeds: the IQM is the mean; mvp ends at 0, 0.1, 0.2 -> 10 %; ttt (lr 1e-3) at 0.1, 0.3, 0.5 -> 30 %
    assert re.search(r"\| franka_reach \| mvp \| 3 \| 0\.655 M \| 10\.0 \[0\.0, 20\.0\]", text)
    assert re.search(r"\| franka_reach \| ttt \| 3 \| 0\.655 M \| 30\.0 \[10\.0, 50\.0\]", text)
    # equal steps: 20 iterations at 2 s (mvp) and 3 s (ttt) -> ratio 1.5
    assert re.search(r"\| franka_reach \| 0\.655 M \| ttt \| 60\.0 \[60\.0, 60\.0\] \| 1\.50 \|", text)
    assert (tmp_path / "docs" / "images" / "results" / "fig3_success_vs_steps.png").stat().st_size > 10_000
    for absent in ("varies `distractor`", "varies `object`", "more than one `method.ttt.lr`"):
        assert absent in text  # each missing section says why it is missing
    assert not (tmp_path / "docs" / "images" / "results" / "fig4_distractors.png").exists()
    assert "deterministic evaluation" not in text  # no run evaluated itself during training


def test_report_adds_the_last_deterministic_evaluation_when_runs_have_one(tmp_path):
    text = write_report(grid(tmp_path / "sweep", eval_every=6), tmp_path / "results.md", reps=4000).read_text()
    # evaluated at iterations 6, 12, 18: the last is at 18 of 20, success + 0.1; mvp: 0.1 * s * 17/19 + 0.1
    expected = 100 * (0.1 + 0.1 * 17 / 19)
    assert re.search(rf"\| franka_reach \| mvp \| 3 \| .* \| {expected:.1f} \[", text)


def test_report_draws_the_lr_ablation_and_the_distractor_bars(tmp_path):
    sweep = grid(tmp_path / "sweep", ttt_lrs=(5e-4, 1e-3, 5e-3), evaluate=True)
    report_main([f"sweep={sweep}", f"out={tmp_path / 'results.md'}", "reps=4000"])
    text = (tmp_path / "results.md").read_text()
    images = tmp_path / "images" / "results"
    assert {"fig3_success_vs_steps.png", "fig4_distractors.png", "ttt_lr_ablation.png"} <= {
        path.name for path in images.iterdir()
    }
    assert "ttt (lr 0.005)" in text and "varies `object`" in text
    assert re.search(r"\| franka_reach \| 0\.005 \| 3 \| 70\.0 \[50\.0, 90\.0\] \|", text)  # 0.5 + 0.2 s
    # distractor bars: mvp, adapt=episodic on size: 0.3 + 0.1 + 0.01 s -> 41 %
    assert re.search(r"\| franka_reach \| size \| mvp \| episodic \| 3 \| 41\.0 \[40\.0, 42\.0\] \|", text)
    assert re.search(r"\| franka_reach \| none \| mvp \| off \| 3 \| 50\.0 \[50\.0, 50\.0\]", text)  # unshifted
    # pooled over color and size (6 scores per method and mode): mvp off 0.30-0.32 twice -> IQM 31 %
    assert re.search(r"\| franka_reach \| mvp \| off \| 2 \| 6 \| 31\.0 \[30\.\d, 3[12]\.\d\] \|", text)


def printed_command(text: str) -> list[str]:
    """The report's header command, split as a shell splits it: its arguments after ``python -m ttt_mc.report``."""
    (command,) = re.findall(r"^Generated by `([^`]*)`", text, flags=re.M)
    words = shlex.split(command)
    assert words[:3] == ["python", "-m", "ttt_mc.report"], command
    return words[3:]


def test_the_header_prints_the_command_that_writes_the_report_again(tmp_path):
    sweep, out = grid(tmp_path / "sweep"), tmp_path / "docs" / "results.md"
    report_main([f"sweep={sweep}", f"out={out}", "reps=50", "seed=3"])
    first = out.read_text()
    arguments = printed_command(first)
    assert typed_settings("report", arguments, ReportSettings) == ReportSettings(str(sweep), str(out), 50, 3)
    out.unlink()
    report_main(arguments)
    assert out.read_text() == first
    # at the defaults the command names only the sweep and the out file, and reads back as the same settings
    default = Report(sweep, out, reps=2000, seed=0)
    assert default.command() == f"python -m ttt_mc.report sweep={sweep} out={out}"
    assert typed_settings("report", printed_command(f"Generated by `{default.command()}`"), ReportSettings) == (
        ReportSettings(str(sweep), str(out), 2000, 0)
    )


def test_shift_bars_put_success_above_return_for_each_task(tmp_path):
    report = Report(grid(tmp_path / "sweep"), tmp_path / "results.md", reps=10, seed=0)
    success, returns = {}, {}
    for task, offset in (("franka_pick", 0.0), ("kuka_pick", 0.1)):
        for category, value in (("none", 0.5), ("mug", 0.2)):
            for label, adapt in (("mvp", "off"), ("ttt", "episodic")):
                key = (task, category, label, adapt)
                success[key] = Estimate(value + offset, value, value + 0.2, 3)
                returns[key] = Estimate(100 * (value + offset), 90 * (value + offset), 110 * (value + offset), 3)
    figure = report.shift_figure("object", ["franka_pick", "kuka_pick"], success, returns)
    axes = figure.axes
    assert [ax.get_title() for ax in axes] == ["franka_pick", "kuka_pick", "", ""]
    assert [ax.get_ylabel() for ax in axes] == ["success rate (%)"] * 2 + ["mean episode return"] * 2
    heights = [[round(bar.get_height(), 6) for bar in ax.patches] for ax in axes]
    # bars series by series (mvp/off, then ttt/episodic), categories in order: none first, then the shifts
    assert heights[1] == [60.0, 30.0, 60.0, 30.0]  # kuka_pick success in percent
    assert heights[3] == [60.0, 30.0, 60.0, 30.0]  # kuka_pick mean return as it is
    assert heights[0] == [50.0, 20.0, 50.0, 20.0]
    assert [t.get_text() for t in axes[2].get_xticklabels()] == ["none", "mug"]
    assert [ax.get_legend() is not None for ax in axes] == [False, True, False, False]
    import matplotlib.pyplot as plt  # after the report chose its backend

    plt.close(figure)


def test_oracle_goal_references_are_curves_of_their_own(tmp_path):
    sweep = tmp_path / "sweep"
    for view, final in ((None, 0.9), ("in_view", 0.6), ("hidden", 0.0)):
        run = make_run(sweep / f"oracle_goal={view}", "oracle", 0, [final * i / 9 for i in range(10)], ttt_lr=None)
        config = OmegaConf.load(run / "config.yaml")
        config.task.env = {"oracle_goal": view}
        OmegaConf.save(config, run / "config.yaml")
    text = write_report(sweep, tmp_path / "results.md", reps=100).read_text()
    assert "from 3 runs (1 seed) and 0 evaluations." in text
    assert "with one seed, each interval is that seed's own value." in text
    for label, percent in (("oracle", "90.0"), ("oracle (goal in view)", "60.0"), ("oracle (goal hidden)", "0.0")):
        assert re.search(rf"\| franka_reach \| {re.escape(label)} \| 1 \| 80 \| {percent} \[", text)
    colors = label_colors(["oracle", "oracle (goal in view)", "oracle (goal hidden)", "mvp", "ttt"])
    assert len(set(colors.values())) == 5


def test_a_patch_grid_policy_is_a_curve_of_its_own_beside_its_method(tmp_path):
    sweep = tmp_path / "sweep"
    for feature, final in (("cls", 0.3), ("patch_grid", 0.1)):
        run = make_run(sweep / f"image_feature={feature}", "mvp", 0, [final * i / 9 for i in range(10)], ttt_lr=None)
        config = OmegaConf.load(run / "config.yaml")
        config.ppo = {"image_feature": feature}
        OmegaConf.save(config, run / "config.yaml")
    text = write_report(sweep, tmp_path / "results.md", reps=100).read_text()
    for label, percent in (("mvp", "30.0"), ("mvp (patch grid)", "10.0")):
        assert re.search(rf"\| franka_reach \| {re.escape(label)} \| 1 \| 80 \| {percent} \[", text)
    colors = label_colors(["mvp", "mvp (patch grid)", "ttt"])
    assert len(set(colors.values())) == 3


def test_an_augmented_run_is_a_curve_of_its_own_beside_its_method(tmp_path):
    sweep = tmp_path / "sweep"
    for augment, final in (("none", 0.3), ("color_jitter", 0.2)):
        run = make_run(sweep / f"augment={augment}", "mvp", 0, [final * i / 9 for i in range(10)], ttt_lr=None)
        config = OmegaConf.load(run / "config.yaml")
        config.method.augment = augment
        OmegaConf.save(config, run / "config.yaml")
    text = write_report(sweep, tmp_path / "results.md", reps=100).read_text()
    for label, percent in (("mvp", "30.0"), ("mvp (color jitter)", "20.0")):
        assert re.search(rf"\| franka_reach \| {re.escape(label)} \| 1 \| 80 \| {percent} \[", text)
    assert len(set(label_colors(["mvp", "mvp (color jitter)", "ttt", "ttt (color jitter)"]).values())) == 4


def test_episode_returns_get_a_figure_and_a_column_when_every_run_logs_them(tmp_path):
    sweep = tmp_path / "sweep"
    for seed in range(3):
        run = make_run(sweep / f"seed={seed}", "mvp", seed, [0.0] * 10, ttt_lr=None)
        metrics = (run / "metrics.csv").read_text().splitlines()
        rows = [line.split(",") for line in metrics[1:]]
        for i, row in enumerate(rows):
            row[4] = "nan" if i == 0 else str(10.0 * (seed + 1) * i)  # no episode ended in the first iteration
        (run / "metrics.csv").write_text("\n".join([metrics[0], *(",".join(row) for row in rows)]) + "\n")
    text = write_report(sweep, tmp_path / "results.md", reps=500).read_text()
    assert "final episode return (IQM [CI])" in text
    assert re.search(
        r"\| franka_reach \| mvp \| 3 \| 80 \| 0\.0 \[0\.0, 0\.0\] \| [0-9.]+ \[[^]]*\] \| 180\.0 \[[0-9.]+, 270\.0\]",
        text,
    )
    assert (tmp_path / "images" / "results" / "fig3_return_vs_steps.png").stat().st_size > 10_000


def test_steps_read_in_millions():
    assert format_steps(4_096_000) == "4.1 M"
    assert format_steps(655_360) == "0.655 M"
    assert format_steps(16_384) == "16.4 k"
    assert format_steps(16) == "16"


def test_nothing_to_report_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="no run folders"):
        write_report(tmp_path, tmp_path / "results.md")
