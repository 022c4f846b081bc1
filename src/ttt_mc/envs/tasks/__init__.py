"""Task registry: every family file exports ``TASKS`` (name -> TaskSpec); they are merged here."""

from __future__ import annotations

from ttt_mc.envs.tasks import cabinet, move, pick, reach
from ttt_mc.envs.tasks.base import TaskSpec

TASKS: dict[str, TaskSpec] = {**reach.TASKS, **cabinet.TASKS, **pick.TASKS, **move.TASKS}
