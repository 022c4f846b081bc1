"""A run folder: resolved config, metrics CSV, checkpoint and learning-curve PNG, each written atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING

import torch
from omegaconf import DictConfig, OmegaConf

from ttt_mc._io import atomic_torch_save, atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure

CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.csv"
CHECKPOINT_FILE = "checkpoint.pt"
CURVES_FILE = "curves.png"


class RunDir:
    """Paths and writers of one training run."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self._curves_figure: Figure | None = None

    @property
    def checkpoint(self) -> Path:
        return self.root / CHECKPOINT_FILE

    @property
    def metrics(self) -> Path:
        return self.root / METRICS_FILE

    @property
    def curves(self) -> Path:
        return self.root / CURVES_FILE

    def save_config(self, cfg: DictConfig) -> None:
        atomic_write_bytes(self.root / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True).encode())

    def load_config(self) -> DictConfig:
        path = self.root / CONFIG_FILE
        if not path.is_file():
            raise FileNotFoundError(f"cannot resume: {path} does not exist (expected a ttt_mc run folder)")
        return OmegaConf.load(path)

    def save_metrics(self, rows: list[dict]) -> None:
        if not rows:
            return
        columns = list(dict.fromkeys(key for row in rows for key in row))  # every column, in order of appearance
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_bytes(self.metrics, text.getvalue().encode())

    def save_checkpoint(self, state: dict) -> None:
        atomic_torch_save(state, self.checkpoint)

    def load_checkpoint(self) -> dict:
        if not self.checkpoint.is_file():
            raise FileNotFoundError(f"cannot resume: no checkpoint at {self.checkpoint}")
        try:
            return torch.load(self.checkpoint, map_location="cpu", weights_only=False)
        except Exception as error:  # a torn or foreign file: say which and why
            raise RuntimeError(f"cannot resume: {self.checkpoint} is not a readable checkpoint ({error})") from error

    def save_curves(self, rows: list[dict], title: str) -> None:
        """Success rate and episode return against environment steps (see :func:`curves_figure`).

        The run redraws one figure: a new matplotlib figure per checkpoint grew the process by about 1 MB a
        figure over its first hundred figures (``benchmarks/soak.py``).
        """
        self._curves_figure = curves_figure(rows, title, self._curves_figure)
        buffer = io.BytesIO()
        self._curves_figure.savefig(buffer, format="png", dpi=110)
        atomic_write_bytes(self.curves, buffer.getvalue())


def curves_figure(rows: list[dict], title: str, fig: Figure | None = None) -> Figure:
    """Success rate and return of the training policy (lines) and of the deterministic evaluations (dots).

    Steps are in millions on at most six ticks, so the labels never run into each other. Draws into ``fig``
    (cleared; one made by this function) when given, else into a new figure (no pyplot: no global state).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    if fig is None:
        fig = Figure(figsize=(10, 3.6))
        FigureCanvasAgg(fig)
        fig.subplots(1, 2)
    ax_success, ax_return = fig.axes
    for ax in fig.axes:
        ax.cla()
    steps = [row["frames"] for row in rows]
    evaluated = [row for row in rows if row.get("eval_success_rate", "") != ""]
    ax_success.plot(steps, [100.0 * row["success_rate"] for row in rows], label="training (sampled actions)")
    ax_return.plot(steps, [row["episode_return"] for row in rows], label="training (sampled actions)")
    if evaluated:
        eval_steps = [row["frames"] for row in evaluated]
        ax_success.plot(
            eval_steps, [100.0 * row["eval_success_rate"] for row in evaluated], "o", label="evaluation (mean action)"
        )
        ax_return.plot(eval_steps, [row["eval_return"] for row in evaluated], "o", label="evaluation (mean action)")
        ax_success.legend(loc="upper left", fontsize="small")
    ax_success.set(ylabel="success rate (%)", ylim=(-2, 102))
    ax_return.set(ylabel="episode return")
    for ax in (ax_success, ax_return):
        ax.set_xlabel("environment steps (millions)")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=6))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1e6:g}"))
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
