"""PNG plots: every recorded variable (all runs overlaid) and the scenario's figure definitions."""
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cosim_master.scenario.model import Scenario  # noqa: E402


def plot_recorded(scenario: Scenario, results: dict, folder: Path) -> list:
    """One PNG with a panel per recorded variable; returns [path]."""
    names = scenario.outputs
    if not names:
        return []
    cols = 2 if len(names) > 1 else 1
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 2.4 * rows), squeeze=False, sharex=True)
    for ax, name in zip(axes.flat, names):
        for run, result in results.items():
            if len(result.data):
                ax.plot(result.data["time"], result.data[name], lw=1, label=run)
        unit = next(iter(results.values())).units.get(name, "")
        ax.set_ylabel(f"{name}\n[{unit}]" if unit else name, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if len(results) > 1:
        axes.flat[0].legend(fontsize=8)
    fig.suptitle(scenario.name)
    fig.tight_layout()
    path = Path(folder) / "recorded.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def _drawable(series, results: dict, derived: dict) -> bool:
    """Whether a figure's series has its column: derived, or recorded by a run that ran (a run
    stopped early leaves the runs after it, and the derived columns that need them, out)."""
    return series.y in derived or (series.run in results and series.y in results[series.run].data.dtype.names)


def plot_figures(scenario: Scenario, results: dict, derived: dict, folder: Path) -> list:
    """The scenario's [[figures]]: each a PNG of the listed series that can be drawn; returns the paths."""
    paths = []
    for figure in scenario.figures:
        if not any(_drawable(s, results, derived) for s in figure.series):
            continue
        fig, ax = plt.subplots(figsize=(7, 3.6))
        for s in figure.series:
            if not _drawable(s, results, derived):
                continue
            columns = derived if s.y in derived else results[s.run].data
            x = derived["time"] if s.y in derived else columns[s.x]
            ax.plot(x, columns[s.y], s.style, lw=1.2, label=s.label or f"{s.run}: {s.y}")
        ax.set_title(figure.title)
        ax.set_xlabel(figure.xlabel)
        ax.set_ylabel(figure.ylabel)
        ax.grid(alpha=0.3)
        if len(figure.series) > 1 or figure.series and figure.series[0].label:
            ax.legend(fontsize=8)
        fig.tight_layout()
        path = Path(folder) / figure.file
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths
