"""PNG figures of a run: one figure per component, one panel per recorded variable, against time; and the
histogram of a paced run's step lateness."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from master.simulation import SimulationResult

MAX_PANELS = 12


def plot_results(result: SimulationResult, out: Path) -> list[Path]:
    """Write ``<component>.png`` for each component with recorded variables; return the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = result.column("time")
    by_component: dict[str, list[str]] = {}
    for column in result.columns:
        by_component.setdefault(column.component, []).append(column.label)
    written = []
    for component, labels in by_component.items():
        labels = labels[:MAX_PANELS]
        figure, axes = plt.subplots(
            len(labels), 1, sharex=True, squeeze=False, figsize=(8.0, 1.0 + 1.6 * len(labels))
        )
        for axis, label in zip(axes[:, 0], labels, strict=True):
            axis.plot(time, result.column(label), linewidth=1.0)
            axis.set_ylabel(label.split(".", 1)[1], fontsize=8)
            axis.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        figure.suptitle(f"{component} ({result.status}, {result.summary['steps']} steps)")
        figure.tight_layout()
        path = out / f"{component}.png"
        figure.savefig(path, dpi=100)
        plt.close(figure)
        written.append(path)
    return written


def plot_lateness(histogram: np.ndarray, bin_width: float, path: Path) -> Path:
    """Write the histogram of the steps' real-time lateness (``histogram``: steps per bin of ``bin_width``
    seconds, from 0) as a PNG, in milliseconds on a logarithmic count axis; return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    used = np.flatnonzero(histogram)
    last = int(used[-1]) + 1 if used.size else 1
    width = max(1, last // 200)  # at most about 200 bars
    counts = np.add.reduceat(histogram[:last], np.arange(0, last, width))
    edges = np.arange(len(counts)) * width * bin_width * 1e3
    figure, axis = plt.subplots(figsize=(8.0, 3.5))
    axis.bar(edges, counts, width=width * bin_width * 1e3, align="edge")
    axis.set_yscale("log")
    axis.set_xlabel("lateness after the step's deadline [ms]")
    axis.set_ylabel("steps")
    axis.set_title(f"real-time lateness of {int(histogram.sum())} steps")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
