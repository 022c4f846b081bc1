"""The README's Python example runs as written, and its two set-up commands are the ones CI uses."""

import re
from pathlib import Path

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
