"""The learning-curve figure of a run: success rate and return against environment steps (``curves.png``)."""

from __future__ import annotations

import io

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator


class CurvesPlot:
    """One figure, redrawn per checkpoint: a new matplotlib figure per checkpoint grew the process by about 1 MB a
    figure over its first hundred figures (``benchmarks/soak.py``)."""

    def __init__(self) -> None:
        self.figure: Figure | None = None

    def png(self, rows: list[dict], title: str) -> bytes:
        """The figure of the metrics ``rows`` as PNG bytes (see :func:`curves_figure`)."""
        self.figure = curves_figure(rows, title, self.figure)
        buffer = io.BytesIO()
        self.figure.savefig(buffer, format="png", dpi=110)
        return buffer.getvalue()


def curves_figure(rows: list[dict], title: str, fig: Figure | None = None) -> Figure:
    """Success rate and return of the training policy (lines) and of the deterministic evaluations (dots).

    Steps are in millions on at most six ticks, so the labels never run into each other. Draws into ``fig``
    (cleared; one made by this function) when given, else into a new figure (no pyplot: no global state).
    """
    if fig is None:
        fig = Figure(figsize=(10, 3.6))
        FigureCanvasAgg(fig)
        fig.subplots(1, 2)
        # fixed margins with room for five-digit returns: tight_layout took three quarters of a redraw
        fig.subplots_adjust(left=0.065, right=0.99, bottom=0.14, top=0.89, wspace=0.2)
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
    return fig
