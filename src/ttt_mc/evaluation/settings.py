"""What an evaluation runs with: :class:`EvaluateSettings`, typed from ``conf/evaluate.yaml`` and the command line.

The command line is Hydra's (``key=value``), with three short forms that name a mapping by its name:
``adapt=episodic`` sets ``adapt.mode``, ``task=NAME`` sets ``task.name`` (the scripted controller's task
without a run) and ``gif=false`` sets ``gif.enabled``. Scene overrides ``task.env.NAME=VALUE`` add to the run's
own scene; no other ``task.*`` key can change at test time. The defaults live in ``conf/evaluate.yaml``
(``adapt``: ``conf/ttt/paper.yaml``'s, a few changed); the dataclasses give their types and rules.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import OverrideParseException

from ttt_mc.align.deployment import ALIGN_RESETS, NEVER
from ttt_mc.errors import UserError
from ttt_mc.ttt.deployment import ADAPT_MODES as TTT_MODES
from ttt_mc.ttt.settings import TTTSettings
from ttt_mc.typed_config import count, one_of

POLICIES = ("trained", "scripted")
# what an evaluating command reports as one line: the scene's own checks (an unknown distractor or shift value)
# raise ValueError, input the user can fix as a missing file is
USER_ERRORS = (ValueError, FileNotFoundError)
ALIGN = "align"  # adapt=align: feature alignment (ttt_mc.align), its variant adapt.align
ADAPT_MODES = (*TTT_MODES, ALIGN)
ROUND_MODES = ("episodic", ALIGN)  # modes that reset at every round: the episodes run in synchronous rounds
SHORT_FORMS = {"adapt": "adapt.mode", "task": "task.name", "gif": "gif.enabled"}


class EvaluationError(UserError):
    """Bad evaluation input: printed as one line, exit status 2."""


@dataclass(kw_only=True)
class AdaptSettings(TTTSettings):
    """``adapt``: deployment-time TTT (:class:`ttt_mc.ttt.DeploymentTTT`) or, ``mode=align``, feature alignment
    (:class:`ttt_mc.align.DeploymentAlignment`, its variant ``align``); ``mode=off`` never adapts. The other
    fields are TTT's own (``conf/ttt/paper.yaml``, the variants and alignment's included); deployment paces itself
    in env steps (``every``) on its last ``window`` frames (``every_k`` is training's). ``moments_episodes``: for a
    run folder without the training features' moments, how many plain-scene episodes of its policy give them.
    ``align_reset``: when alignment forgets what it learnt of the deployment scene, at each round or never."""

    mode: str = one_of(ADAPT_MODES)
    every: int = count()
    window: int = count()
    moments_episodes: int = count()
    align_reset: str = one_of(ALIGN_RESETS)


@dataclass(kw_only=True)
class GifSettings:
    """``gif``: one episode of env 0, wrist view beside the overview camera."""

    enabled: bool
    size: int = count()
    stride: int = count()


@dataclass(kw_only=True)
class TaskSelection:
    """``task``: the scripted controller's task without a run (``name``), and the scene overrides (``env``)."""

    name: str | None
    env: dict[str, Any]


@dataclass(kw_only=True)
class EvaluateSettings:
    """``conf/evaluate.yaml``: which policy, on which scene, for how many episodes, adapting or not.

    Each field's rule is checked where every command's settings are (:func:`~ttt_mc.typed_config.typed_config`),
    :meth:`check` what they must agree on; what to evaluate, a run or a checkpoint, is checked by
    :func:`~ttt_mc.evaluation.evaluate.evaluate`."""

    run: str | None
    checkpoint: str | None
    policy: str = one_of(POLICIES)
    task: TaskSelection
    episodes: int = count()
    deterministic: bool
    num_envs: int = count()
    num_workers: int = count()
    seed: int = count(minimum=0)
    threads: int = count()
    device: str
    name: str | None
    out: str | None
    adapt: AdaptSettings
    gif: GifSettings

    def check(self) -> None:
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
        mode = self.adapt.mode
        if mode == ALIGN:
            mode = f"{ALIGN}-{self.adapt.align}" + ("-reset-never" if self.adapt.align_reset == NEVER else "")
        parts.append("scripted" if self.policy == "scripted" else f"adapt-{mode}")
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
