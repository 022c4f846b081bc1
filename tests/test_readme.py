"""The README's Python example runs as written, its two set-up commands are the ones CI uses, and its example of
the main job's closing summary is what the main job prints."""

import re
from pathlib import Path

from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.training.summary import run_summary

README = Path(__file__).resolve().parents[1] / "README.md"


def code_blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(), flags=re.S)


def test_python_api_example_runs():
    (example,) = [block for block in code_blocks("python") if "TTTHook" in block]
    namespace: dict = {}
    exec(compile(example, str(README), "exec"), namespace)
    assert namespace["ttt"].updates == 2
    assert namespace["encoder"].embed_dim == 192


def test_ci_runs_the_readme_test_command():
    setup = [line for block in code_blocks("bash") for line in block.splitlines() if "pytest" in line]
    assert len(setup) == 1
    ci_script = (README.parent / ".ci" / "run").read_text().splitlines()
    assert setup[0] in ci_script


def test_main_job_summary_example_is_what_the_main_job_prints():
    (example,) = [block for block in code_blocks("text") if block.startswith("run folder: ")]
    lines = example.splitlines()
    reached = re.fullmatch(
        r"reached: ([\d.]+) % success, return ([\d.]+) over the last (\d+) training episodes, "
        r"after ([\d,]+) env steps \((\d+) steps/s\)",
        lines[2],
    )
    assert reached, lines[2]
    success, episode_return, episodes, frames, fps = reached.groups()
    row = {
        "success_rate": float(success) / 100,
        "episode_return": float(episode_return),
        "episodes": int(episodes),
        "frames": int(frames.replace(",", "")),
        "fps": float(fps),
    }
    with initialize_config_dir(str(config_dir()), version_base=None):
        main_job = compose("config")
    assert row["frames"] == main_job.scale.num_envs * main_job.scale.horizon * main_job.scale.iterations
    assert run_summary([row], main_job, lines[0].removeprefix("run folder: ")) == lines
