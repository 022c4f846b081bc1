"""What an evaluation runs with: :class:`EvaluateSettings`, typed from ``conf/evaluate.yaml`` and the command line.

The command line is Hydra's (``key=value``), with two short forms that name a mapping by its name:
``adapt=episodic`` sets ``adapt.mode`` and ``task=NAME`` sets ``task.name`` (the scripted controller's task
without a run). Scene overrides ``task.env.NAME=VALUE`` add to the run's own scene; no other ``task.*`` key
can change at test time. The defaults live in ``conf/evaluate.yaml``; the dataclasses give their types.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import OverrideParseException

from ttt_mc.errors import UserError
from ttt_mc.ttt.deployment import ADAPT_MODES
from ttt_mc.ttt.settings import TTTRoundConfig
from ttt_mc.typed_config import count

POLICIES = ("trained", "scripted")
# what an evaluating command reports as one line: the scene's own checks (an unknown distractor or shift value)
# raise ValueError, input the user can fix as a missing file is
USER_ERRORS = (ValueError, FileNotFoundError)
SHORT_FORMS = {"adapt": "adapt.mode", "task": "task.name"}


class EvaluationError(UserError):
    """Bad evaluation input: printed as one line, exit status 2."""


@dataclass(kw_only=True)
class AdaptSettings(TTTRoundConfig):
    """``adapt``: deployment-time TTT (:class:`ttt_mc.ttt.DeploymentTTT`); ``mode=off`` never adapts. The other
    fields are ``method.ttt``'s of the same name (their rules), the TTT variants included; deployment paces itself
    in env steps (``every``) on its last ``window`` frames."""

    mode: str
    every: int = count()
    window: int = count()
    steps: int = count()  # gradient steps per adaptation


@dataclass
class GifSettings:
    """``gif``: one episode of env 0, wrist view beside the overview camera."""

    enabled: bool
    size: int
    stride: int


@dataclass
class TaskSelection:
    """``task``: the scripted controller's task without a run (``name``), and the scene overrides (``env``)."""

    name: str | None
    env: dict[str, Any]


@dataclass
class EvaluateSettings:
    """``conf/evaluate.yaml``: which policy, on which scene, for how many episodes, adapting or not.

    Built, its values have been checked: every count positive, a known policy and adaptation mode (what to
    evaluate, a run or a checkpoint, is checked by :func:`~ttt_mc.evaluation.evaluate.evaluate`)."""

    run: str | None
    checkpoint: str | None
    policy: str
    task: TaskSelection
    episodes: int
    deterministic: bool
    num_envs: int
    num_workers: int
    seed: int
    threads: int
    device: str
    name: str | None
    out: str | None
    adapt: AdaptSettings
    gif: GifSettings

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise EvaluationError(f"policy={self.policy!r}; expected one of {POLICIES}")
        if self.adapt.mode not in ADAPT_MODES:
            raise EvaluationError(f"adapt={self.adapt.mode!r}; expected one of {ADAPT_MODES}")
        counts = {
            "episodes": self.episodes,
            "num_envs": self.num_envs,
            "num_workers": self.num_workers,
            "threads": self.threads,
            "gif.size": self.gif.size,
            "gif.stride": self.gif.stride,
        }
        for key, value in counts.items():
            if value <= 0:
                raise EvaluationError(f"{key}={value}: expected a positive integer")
        if self.policy == "scripted" and self.adapt.mode != "off":
            raise EvaluationError("the scripted controller acts on the oracle state: there is no encoder to adapt")

    @property
    def scene(self) -> dict[str, Any]:
        """The scene overrides, on top of the run's own ``task.env``."""
        return dict(self.task.env)

    def output_name(self) -> str:
        """The file stem under ``eval/``: ``name``, or the scene overrides and the adaptation mode."""
        if self.name is not None:
            return str(self.name)
        parts = [f"{key}-{value}" for key, value in sorted(self.scene.items())] or ["default"]
        parts.append("scripted" if self.policy == "scripted" else f"adapt-{self.adapt.mode}")
        return "_".join(parts)


def evaluation_overrides(arguments: Sequence[str]) -> list[str]:
    """The command line as Hydra composes it: the short forms written out, scene options added (``++``: the
    run's scene is not in ``conf/evaluate.yaml``), any other ``task.*`` key refused."""
    try:
        parsed = OverridesParser.create().parse_overrides(list(arguments))
    except OverrideParseException as error:
        raise EvaluationError(f"expected key=value: {str(error).splitlines()[0]}") from None
    overrides = []
    for override in parsed:
        key = override.key_or_group
        if key.startswith("task."):
            option = key.removeprefix("task.env.")
            if option == key or not option or "." in option:
                raise EvaluationError(f"{key!r} is not a scene option (expected task.env.NAME=VALUE)")
        elif key not in SHORT_FORMS:
            overrides.append(override.input_line)
            continue
        overrides.append(f"++{SHORT_FORMS.get(key, key)}={override.get_value_element_as_str()}")
    return overrides
