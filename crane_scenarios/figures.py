"""Figures of a crane run, laid out like the thesis': position, error, pressures, motor speed, modes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from crane_scenarios.metrics import RPM_PER_RAD_S, reopening_index


def scenario_figures(column: Callable[[str], np.ndarray], title: str, out: Path) -> list[Path]:
    """Write ``scenario.png`` (the whole run) and, if the POCVs reopen, ``reopening.png`` (a zoom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = column("time")
    written = [out / "scenario.png"]
    _draw(plt, column, time, slice(1, None), title, written[0])
    reopened = reopening_index(column("controller.pocv_open"))
    if reopened is not None:
        step = time[1] - time[0]
        window = slice(max(reopened - round(1.0 / step), 1), reopened + round(4.0 / step))
        written.append(out / "reopening.png")
        _draw(plt, column, time, window, f"{title}: POCV reopening at t = {time[reopened]:.3f} s", written[1])
    return written


def _draw(plt, column, time, rows: slice, title: str, path: Path) -> None:
    t = time[rows]
    figure, axes = plt.subplots(5, 1, sharex=True, figsize=(9.0, 11.0))
    position = 1e3 * column("mechanics.cylinder_position")[rows]
    reference = 1e3 * column("controller.cylinder_position_reference")[rows]
    axes[0].plot(t, reference, "k--", linewidth=1.0, label="reference x_ref")
    axes[0].plot(t, position, linewidth=1.0, label="cylinder x")
    axes[0].set_ylabel("position [mm]")
    axes[1].plot(t, position - reference, linewidth=1.0)
    axes[1].set_ylabel("x - x_ref [mm]")
    axes[2].plot(t, 1e-5 * column("hydraulics.pressure_A")[rows], linewidth=1.0, label="p_A")
    axes[2].plot(t, 1e-5 * column("hydraulics.pressure_pump_A")[rows], linewidth=1.0, label="p_PA")
    axes[2].set_ylabel("pressure [bar]")
    axes[3].plot(
        t,
        RPM_PER_RAD_S * column("controller.motor_speed_reference")[rows],
        "k--",
        linewidth=1.0,
        label="reference",
    )
    axes[3].plot(t, RPM_PER_RAD_S * column("hydraulics.motor_speed")[rows], linewidth=1.0, label="motor")
    axes[3].set_ylabel("motor speed [rpm]")
    axes[4].step(t, column("controller.mode")[rows], where="post", linewidth=1.0, label="mode")
    axes[4].step(t, column("controller.pocv_open")[rows], where="post", linewidth=1.0, label="POCV open")
    axes[4].set_ylabel("mode, POCV")
    axes[4].set_yticks([0, 1, 2, 3, 4, 5, 9])
    axes[4].set_xlabel("time [s]")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(loc="best", fontsize=8)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
