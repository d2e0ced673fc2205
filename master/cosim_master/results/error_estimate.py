"""A run's own coupling error, estimated without a reference: the run at h against the same
run at h/2 (Richardson). With e(h) ≈ C h^p, e(h) ≈ |y_h − y_{h/2}| · 2^p / (2^p − 1); for the
first-order schemes of this master (p = 1) the factor is 2, and it is at most 2 for any
p ≥ 1, so 2 |y_h − y_{h/2}| is the estimate reported.
"""
from pathlib import Path

import numpy as np

from cosim_master.results.folder import chunks
from cosim_master.results.run_result import RunResult


FACTOR = 2.0            # 2^p / (2^p − 1) for p = 1; an upper value for p ≥ 1


def estimate(result: RunResult, half: RunResult, variables: list, rows: int = 8192) -> tuple:
    """{variable: {max, relative, at_time, scale}} of the estimated error of ``result`` (step
    h) from ``half`` (the same run at h/2), compared at the points of ``result``; and the
    thinned time series of the estimate (time, one column per variable) for a figure."""
    peak = {v: (0.0, 0.0) for v in variables}           # (estimate, time)
    scale = {v: 0.0 for v in variables}
    series, stride = [], 1
    for coarse, fine in zip(chunks(result, rows), chunks(half, 2 * rows)):
        fine = fine[::2]                                 # the points of the run at h
        n = min(len(coarse), len(fine))
        coarse, fine = coarse[:n], fine[:n]
        if not np.allclose(coarse["time"], fine["time"], rtol=0, atol=1e-9 * max(1.0, abs(coarse["time"][-1]))):
            raise ValueError("the two runs do not share their communication points")
        block = np.empty((n, len(variables) + 1))
        block[:, 0] = coarse["time"]
        for j, v in enumerate(variables):
            error = FACTOR * np.abs(coarse[v] - fine[v])
            k = int(np.argmax(error))
            if error[k] > peak[v][0]:
                peak[v] = (float(error[k]), float(coarse["time"][k]))
            scale[v] = max(scale[v], float(np.max(np.abs(fine[v]))))
            block[:, j + 1] = error
        series.append(block[::stride])
        if sum(len(b) for b in series) > 20000:          # keep the figure's data bounded
            series = [np.concatenate(series)[::2]]
            stride *= 2
    table = {v: {"max": peak[v][0], "relative": peak[v][0] / (scale[v] or 1.0), "at_time": peak[v][1],
                 "scale": scale[v]} for v in variables}
    return table, (np.concatenate(series) if series else np.zeros((0, len(variables) + 1)))


def plot(series: dict, variables: list, table: dict, step: float, path: Path) -> Path:
    """error_estimate.png: each variable's estimated error relative to its largest magnitude."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4))
    for j, v in enumerate(variables):
        scale = table[v]["scale"] or 1.0
        ax.semilogy(series[:, 0], np.maximum(series[:, j + 1] / scale, 1e-12), lw=1, label=v)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("estimated error / max |y|")
    ax.set_title(f"coupling error at h = {step:g} s, estimated from the run at h/2")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
