"""Picture gallery of every task and variant: ``python -m ttt_mc.envs.gallery [out=docs/images] [shifts=true]``.

For each task in ``TASK_NAMES`` and each value of its variant options (``object``, ``distractor``; for the reach
tasks ``goal_color`` and ``distractor``), the first observation after a reset is saved as
``<task>[_<option>-<value>]_{wrist,overview}.png`` (the policy's wrist view, and a free camera looking at robot
and props from behind the robot), plus a labelled contact sheet ``gallery.png`` and a sheet of the eight plain
tasks, ``tasks.png`` (the README's figure). ``shifts=true`` writes only the test-time shifts of ``envs/shifts.py``
on FrankaReach (scene shifts and reach options) and their sheet ``shifts.png``. A Hydra app on ``conf/gallery.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from ttt_mc._cli import hydra_command
from ttt_mc.envs import TASK_NAMES, make_env
from ttt_mc.envs.render import FrameRenderer
from ttt_mc.envs.shifts import one_at_a_time, task_shifts
from ttt_mc.envs.tasks import TASKS
from ttt_mc.errors import ConfigError

SHIFT_TASK = "franka_reach"
VIEWS = ("wrist", "overview")
SHEET_THUMB = 112  # contact-sheet thumbnail size (px)
LABEL_HEIGHT = 14
OVERVIEW_LOOKAT = (0.55, 0.0, 0.5)
OVERVIEW_DISTANCE, OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION = 1.9, 135.0, -30.0  # metres, degrees


@dataclass
class GallerySettings:
    """``conf/gallery.yaml``: the output folder, image size, reset seed, which tasks, or only the shifts."""

    out: str = "docs/images"
    size: int = 224
    seed: int = 0
    tasks: list[str] = field(default_factory=list)  # empty: every task
    shifts: bool = False

    def __post_init__(self) -> None:
        if self.size < 1:
            raise ConfigError(f"size={self.size}: expected a positive image size in pixels")
        unknown = [task for task in self.tasks if task not in TASKS]
        if unknown:
            raise ConfigError(f"tasks={self.tasks}: unknown task {unknown[0]!r}; expected names from {sorted(TASKS)}")


def variant_label(task: str, options: dict[str, str]) -> str:
    return "_".join([task, *(f"{k}-{v}" for k, v in options.items())])


def render_variant(task: str, options: dict[str, str], size: int, seed: int) -> dict[str, np.ndarray]:
    """Wrist and overview pictures (size, size, 3) of the first observation of ``task`` with ``options``."""
    env = make_env(task, 1, size, pixels=True, seed=seed, num_workers=1, **options)
    try:
        td = env.reset()
        wrist = td["pixels"][0].permute(1, 2, 0).numpy()
        overview = np.empty((1, size, size, 3), dtype=np.uint8)
        renderer = FrameRenderer(env.model, overview_camera(), size)
        try:
            renderer.render_rows(env.sim.render_state()[:1], overview)
        finally:
            renderer.close()
        return {"wrist": wrist, "overview": overview[0]}
    finally:
        env.close()


def overview_camera() -> mujoco.MjvCamera:
    """A free camera behind and beside the robot (like the PixMC cabinet image), framing robot and props."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = OVERVIEW_LOOKAT
    cam.distance, cam.azimuth, cam.elevation = OVERVIEW_DISTANCE, OVERVIEW_AZIMUTH, OVERVIEW_ELEVATION
    return cam


def save_png(image: np.ndarray, path: Path) -> None:
    """Save as a lossless, optimised RGB PNG (flat-shaded renders compress to about 10-20 kB at 224 px)."""
    Image.fromarray(image).save(path, optimize=True)


def contact_sheet(rows: list[tuple[str, dict[str, np.ndarray]]], cols: int = 2) -> np.ndarray:
    """One labelled (wrist, overview) thumbnail pair per variant, ``cols`` pairs side by side."""
    cell_w, cell_h = 2 * SHEET_THUMB, SHEET_THUMB + LABEL_HEIGHT
    nrows = (len(rows) + cols - 1) // cols
    sheet = Image.new("RGB", (cols * cell_w, nrows * cell_h), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (label, views) in enumerate(rows):
        x, y = (i % cols) * cell_w, (i // cols) * cell_h
        draw.text((x + 3, y + 1), label, fill="black")
        for j, view in enumerate(VIEWS):
            thumb = Image.fromarray(views[view]).resize((SHEET_THUMB, SHEET_THUMB), Image.BILINEAR)
            sheet.paste(thumb, (x + j * SHEET_THUMB, y + LABEL_HEIGHT))
    return np.asarray(sheet)


def write_gallery(out: Path, size: int = 224, seed: int = 0, tasks: list[str] | None = None) -> list[Path]:
    """Render and save every (task, variant); returns the written paths (the contact sheet last)."""
    out.mkdir(parents=True, exist_ok=True)
    written, rows = [], []
    for task in tasks or TASK_NAMES:
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; valid names: {sorted(TASKS)}")
        for options in one_at_a_time(TASKS[task].shift_values):
            rows.append(save_variant(out, task, options, size, seed, written))
    plain = [(label, views) for label, views in rows if label in TASKS]
    written.append(out / "tasks.png")
    save_png(contact_sheet(plain, cols=4), written[-1])
    written.append(out / "gallery.png")
    save_png(contact_sheet(rows), written[-1])
    return written


def save_variant(out: Path, task: str, options: dict[str, str], size: int, seed: int, written: list[Path]) -> tuple:
    """Render one variant, save its views (appending the paths to ``written``); return its contact-sheet row."""
    label = variant_label(task, options)
    views = render_variant(task, options, size, seed)
    for view in VIEWS:
        written.append(out / f"{label}_{view}.png")
        save_png(views[view], written[-1])
    return label, views


def write_shift_gallery(out: Path, size: int = 224, seed: int = 0) -> list[Path]:
    """Every test-time shift on ``SHIFT_TASK``, one option at a time, and the sheet ``shifts.png`` (the plain
    task first, for comparison; its own images are the main gallery's and are not rewritten)."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    rows = [(SHIFT_TASK, render_variant(SHIFT_TASK, {}, size, seed))]
    for options in one_at_a_time(task_shifts(TASKS[SHIFT_TASK]))[1:]:
        rows.append(save_variant(out, SHIFT_TASK, options, size, seed, written))
    written.append(out / "shifts.png")
    save_png(contact_sheet(rows, cols=4), written[-1])
    return written


def gallery(settings: GallerySettings) -> None:
    out = Path(settings.out)
    if settings.shifts:
        paths = write_shift_gallery(out, settings.size, settings.seed)
    else:
        paths = write_gallery(out, settings.size, settings.seed, settings.tasks)
    total = sum(p.stat().st_size for p in paths)
    print(f"wrote {len(paths)} images to {out} ({total / 1e6:.2f} MB)")


main = hydra_command("gallery", GallerySettings, gallery)


if __name__ == "__main__":
    main()
