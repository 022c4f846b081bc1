"""The shipped grids: each experiment config expands to the runs it promises, each in a folder of its own."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from ttt_mc._paths import config_dir
from ttt_mc.experiments.runner import register_resolvers, run_folder_name


def expand(experiment: str, *overrides: str) -> tuple[object, list[list[str]]]:
    """The composed config of ``+experiment=NAME`` and the override list of every job its sweep launches."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        cfg = compose("config", [f"+experiment={experiment}", *overrides], return_hydra_config=True)
    params = [f"{key}={value}" for key, value in cfg.hydra.sweeper.params.items()]
    parsed = OverridesParser.create().parse_overrides(params + list(overrides))
    (jobs,) = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    return cfg, jobs


@pytest.mark.parametrize(
    ("experiment", "runs", "scale", "swept"),
    [
        ("paper_fig3", 8 * 3 * 3, "paper", {"task", "method", "seed"}),
        ("paper_fig4", 4 * 3 * 2 * 3, "paper", {"task", "task.env.distractor", "method", "seed"}),
        ("paper_fig5", 4 * 4 * 2 * 3, "paper", {"task", "task.env.object", "method", "seed"}),
        ("paper_ttt_lr", 4 * 3 * 3, "paper", {"task", "method", "method.ttt.lr", "seed"}),
        ("cpu_reach", 2 * 3, "cpu_long", {"task", "method", "seed"}),
        ("encoder71_reach", 3 * 3, "cpu_long", {"task", "method", "seed"}),
        ("encoder71_reach_4m", 1, "cpu_long", {"task", "method", "seed"}),
        ("fast_reach", 1, "cpu_long", {"task", "method", "seed"}),
        ("pixel_pick", 2, "cpu_long", {"task", "method", "seed"}),
        ("pixel_pick_state", 1, "cpu_long", {"task", "method", "ppo.joint_input", "seed"}),
        ("pixel_pick_unshared", 1, "cpu_long", {"task", "method", "ppo.shared_embedding", "seed"}),
        ("pixel_pick_minibatch", 1, "cpu_long", {"task", "method", "ppo.minibatches", "seed"}),
        ("robust_reach", 2 * 2 * 3, "cpu_long", {"task", "method", "method.augment", "seed"}),
        ("scratch_reach", 3, "cpu_long", {"task", "method", "seed"}),
    ],
)
def test_experiment_expands_to_its_grid(experiment, runs, scale, swept):
    cfg, jobs = expand(experiment)
    assert cfg.scale.name == scale
    assert cfg.hydra.sweep.dir == f"runs/{experiment}"
    assert len(jobs) == runs
    assert {override.split("=")[0] for job in jobs for override in job} == swept
    folders = {run_folder_name(",".join(sorted(job))) for job in jobs}
    assert len(folders) == runs  # no two runs share a folder
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        for job in (jobs[0], jobs[-1]):  # every swept key is one the config has (composing checks it)
            job_cfg = compose("config", [f"+experiment={experiment}", *job])
            assert job_cfg.scale.name == scale


def test_the_fast_path_check_runs_the_fast_path_at_the_grid_s_budget():
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        fast = compose("config", ["+experiment=fast_reach", "task=franka_reach", "method=mvp"])
        grid = compose("config", ["+experiment=encoder71_reach", "task=franka_reach", "method=mvp"])
    assert fast.perf == "fast"
    assert fast.scale == grid.scale and fast.encoder == grid.encoder and fast.ppo == grid.ppo


@pytest.mark.parametrize(
    ("experiment", "setting", "iterations_differ"),
    [
        ("pixel_pick_state", "ppo.joint_input=state", True),
        ("pixel_pick_unshared", "ppo.shared_embedding=false", False),
        ("pixel_pick_minibatch", "ppo.minibatches=2", False),
    ],
)
def test_a_pick_diagnostic_differs_from_the_pick_grid_in_its_one_setting(experiment, setting, iterations_differ):
    overrides = ["task=franka_pick", "method=mvp", "seed=0"]
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        grid = compose("config", ["+experiment=pixel_pick", *overrides])
        diagnostic = compose("config", [f"+experiment={experiment}", *overrides, setting])
    key = setting.split("=")[0].removeprefix("ppo.")
    assert {k for k in grid.ppo if grid.ppo[k] != diagnostic.ppo[k]} == {key}
    scale_differs = {k for k in grid.scale if grid.scale[k] != diagnostic.scale[k]}
    assert scale_differs == ({"iterations"} if iterations_differ else set())
    assert grid.task == diagnostic.task and grid.method == diagnostic.method and grid.encoder == diagnostic.encoder


def test_the_4m_run_takes_pixmcs_reach_budget_in_env_steps():
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        run = compose("config", ["+experiment=encoder71_reach_4m", "task=franka_reach"])
        paper = compose("config", ["scale=paper", "task=franka_reach"])
    assert run.scale.iterations * run.scale.num_envs * run.scale.horizon == 4_096_000
    assert paper.task.iterations * paper.scale.num_envs * paper.scale.horizon == 4_096_000


def test_cpu_reach_scale_field_and_command_line_overrides():
    cfg, jobs = expand("cpu_reach", "scale.iterations=300", "seed=7")
    assert cfg.scale.iterations == 300
    assert {override for job in jobs for override in job if override.startswith("seed")} == {"seed=7"}
    assert len(jobs) == 2


def launcher(*overrides: str):
    register_resolvers()
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        return compose("config", list(overrides), return_hydra_config=True).hydra.launcher


def test_local_launcher_runs_as_many_as_the_cores_hold(monkeypatch):
    from ttt_mc.experiments import runner

    monkeypatch.setattr(runner, "available_cpus", lambda: 8)
    local = launcher("scale.threads=1", "scale.num_workers=2")
    assert "joblib" in local._target_ and local.n_jobs == 2  # 8 cores / (1 thread + 2 render workers)


def test_slurm_launcher_config_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    slurm = launcher("hydra/launcher=slurm")
    assert "submitit" in slurm._target_ and slurm.gpus_per_node == 1
    assert slurm.submitit_folder.startswith("runs/multirun/")


def test_cpu_reach_runs_seed_by_seed_so_a_stopped_grid_compares_the_methods_on_the_same_seeds():
    _, jobs = expand("cpu_reach")
    order = [(job_dict["seed"], job_dict["method"]) for job_dict in (dict(o.split("=") for o in job) for job in jobs)]
    assert order == [("0", "mvp"), ("0", "ttt"), ("1", "mvp"), ("1", "ttt"), ("2", "mvp"), ("2", "ttt")]


def test_the_anchored_adam_method_is_the_papers_ttt_with_adam_and_a_weight_anchor():
    """``method=ttt_adam_anchor`` (the encoder71_reach grid's third method) differs from ``method=ttt`` in its name,
    its optimiser and its anchor only, so the grid compares that variant, nothing else."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        ttt, variant = (compose("config", [f"method={name}"]).method for name in ("ttt", "ttt_adam_anchor"))
    assert variant.name == "ttt_adam_anchor" and (variant.ttt.optimizer, variant.ttt.anchor) == ("adam", "weights")
    differing = {key for key in ttt.ttt if ttt.ttt[key] != variant.ttt[key]}
    assert differing == {"optimizer", "anchor"}
    from ttt_mc.assembly.config import validate_config

    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        settings = validate_config(compose("config", ["method=ttt_adam_anchor"])).method.ttt
    assert (settings.optimizer, settings.anchor, settings.anchor_weight) == ("adam", "weights", 1.0)
