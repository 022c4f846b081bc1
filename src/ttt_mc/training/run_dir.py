"""A run folder: resolved config, metrics CSV, checkpoint and learning-curve PNG, each written atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from ttt_mc._io import atomic_torch_save, atomic_write_bytes

CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.csv"
CHECKPOINT_FILE = "checkpoint.pt"
CURVES_FILE = "curves.png"


class RunDir:
    """Paths and writers of one training run."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self._curves_figure = None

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
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(rows[0]))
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
        """Success rate and episode return against environment steps.

        One figure per run, cleared and redrawn: a new matplotlib figure per checkpoint grew the process by about
        1 MB a figure over its first hundred figures (``benchmarks/soak.py``).
        """
        if self._curves_figure is None:
            from matplotlib.figure import Figure  # no pyplot: no global figure manager, no GUI backend

            self._curves_figure = Figure(figsize=(10, 3.6))
            self._curves_figure.subplots(1, 2)
        fig = self._curves_figure
        ax_success, ax_return = fig.axes
        for ax in fig.axes:
            ax.cla()
        frames = [row["frames"] for row in rows]
        ax_success.plot(frames, [100.0 * row["success_rate"] for row in rows])
        ax_success.set(xlabel="environment steps", ylabel="success rate (%)", ylim=(-2, 102))
        ax_return.plot(frames, [row["episode_return"] for row in rows])
        ax_return.set(xlabel="environment steps", ylabel="episode return")
        for ax in (ax_success, ax_return):
            ax.grid(alpha=0.3)
        fig.suptitle(title)
        fig.tight_layout()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=110)
        atomic_write_bytes(self.curves, buffer.getvalue())
