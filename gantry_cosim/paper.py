"""The paper's figure set (Figs 6-16) from the results of the scenarios in scenarios/paper/.

Reads each scenario's results.csv, results-rigid.csv and derived.csv under one folder (as
written by ``gantry-cosim run scenarios/paper/*.toml --out DIR``) and draws the figures with
the paper's panels. Crane-specific on purpose: the generic master knows nothing of it.
"""
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cosim_master import read_csv  # noqa: E402

BANG_BANG = ("bang-bang-3m", "bang-bang-6m", "bang-bang-12m")
HARMONIC = ("harmonic-0.1", "harmonic-0.5", "harmonic-0.95")
LABELS = {"bang-bang-3m": "3 m", "bang-bang-6m": "6 m", "bang-bang-12m": "12 m",
          "harmonic-0.1": "0.1 ω_n", "harmonic-0.5": "0.5 ω_n", "harmonic-0.95": "0.95 ω_n"}


def _load(folder, name):
    base = Path(folder) / name
    if not (base / "results.csv").exists():
        raise FileNotFoundError(f"{base / 'results.csv'} not found: run gantry-cosim run scenarios/paper/{name}.toml "
                                f"--out {folder}")
    runs = {"flexible": read_csv(base / "results.csv")}
    if (base / "results-rigid.csv").exists():
        runs["rigid"] = read_csv(base / "results-rigid.csv")
    if (base / "derived.csv").exists():
        runs["derived"] = read_csv(base / "derived.csv")
    return runs


def _estimated(folder, cases, variable):
    """" (estimated coupling error …)" for a figure's title from the cases' summary.json
    (written by run --estimate-error), or "" when they have none."""
    import json
    found = []
    for case in cases:
        summary = Path(folder) / case / "summary.json"
        entry = json.loads(summary.read_text()).get("error_estimate", {}) if summary.exists() else {}
        e = entry.get("variables", {}).get(variable)
        if e is not None:
            found.append((LABELS[case], 100 * e["relative"], entry["step"]))
    if not found:
        return ""
    return (f"\nestimated coupling error at h = {found[0][2] * 1e3:g} ms (of max |y|): "
            + ", ".join(f"{label} {pct:.2g} %" for label, pct, _ in found))


def _panels(cases, data, draw, title, ylabel, path):
    fig, axes = plt.subplots(len(cases), 1, figsize=(7.5, 2.3 * len(cases)), sharex=True, squeeze=False)
    for ax, case, letter in zip(axes[:, 0], cases, "abc"):
        draw(ax, data[case])
        ax.set_title(f"({letter}) {LABELS[case]}", fontsize=9, loc="left")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _flex_rigid(column):
    def draw(ax, runs):
        ax.plot(runs["flexible"]["time"], runs["flexible"][column], lw=1, label="flexible")
        ax.plot(runs["rigid"]["time"], runs["rigid"][column], "--", lw=1, label="rigid")
    return draw


def _derived(column, label):
    def draw(ax, runs):
        ax.plot(runs["derived"]["time"], runs["derived"][column], lw=1, label=label)
    return draw


def _overlay(cases, data, column, title, ylabel, path, statics=None):
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    for case, style in zip(cases, ("-", "--", ":")):
        line, = ax.plot(data[case]["flexible"]["time"], data[case]["flexible"][column], style, lw=1.1,
                        label=LABELS[case])
        if statics:
            ax.axhline(statics[case], color=line.get_color(), lw=0.8, alpha=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _static_midpoint(x_end):
    """Static c_p deflection with the trolley and payload at rest at x_end (paper Fig 12)."""
    from crane_frame import FrameModel, GantryGeometry
    model = FrameModel(GantryGeometry().mesh())
    load = [0.0, -(50.0 + 1200.0) * 9.81, 0.0]
    return float(model.midpoint(model.static_state(min(max(x_end, 0.0), model.span), load))[1])


def _figure6(folder, out):
    from coupled_oscillators import OscillatorParameters, PendulumParameters, monolithic
    runs = _load(folder, "msd-pendulum")["flexible"]
    ref = monolithic(OscillatorParameters(), PendulumParameters(), runs["time"])
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 4.8), sharex=True)
    for ax, column, k, label in ((axes[0], "cart.x", 0, "x [m]"), (axes[1], "pendulum.theta", 2, "θ [rad]")):
        ax.plot(runs["time"], runs[column], lw=1.2, label="co-simulation (Newmark-β + RK4)")
        ax.plot(runs["time"], ref[:, k], "--", lw=1, label="monolithic RK45 (ODE45)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title("(a) cart displacement", fontsize=9, loc="left")
    axes[1].set_title("(b) swing angle", fontsize=9, loc="left")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Fig 6: pendulum on a mass-spring-damper", fontsize=10)
    fig.tight_layout()
    path = out / "fig06_msd_pendulum.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def paper_figures(folder: Path | str, out: Path | str | None = None, log: Callable = print) -> list:
    """Draw every figure whose scenarios have results in ``folder``; returns the paths."""
    folder = Path(folder)
    out = Path(out) if out else folder / "figures"
    if not any((folder / c / "results.csv").exists() for c in ("msd-pendulum", *BANG_BANG, *HARMONIC)):
        return []
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if (folder / "msd-pendulum" / "results.csv").exists():
        paths.append(_figure6(folder, out))
    if all((folder / c / "results.csv").exists() for c in BANG_BANG):
        data = {c: _load(folder, c) for c in BANG_BANG}

        def drive(ax, runs):
            ax.plot(runs["flexible"]["time"], runs["flexible"]["payload.f_drive"], lw=1, label="force [N]")
            ax2 = ax.twinx()
            ax2.plot(runs["flexible"]["time"], runs["flexible"]["payload.x_T"], "C1", lw=1)
            ax2.set_ylabel("x_T [m]", color="C1")
        paths.append(_panels(BANG_BANG, data, drive, "Fig 7: bang-bang force (left) and trolley position (right)",
                             "f [N]", out / "fig07_bang_bang_force_position.png"))
        paths.append(_panels(BANG_BANG, data, _flex_rigid("payload.theta"), 
                             "Fig 8: θ, bang-bang" + _estimated(folder, BANG_BANG, "payload.theta"),
                             "θ [rad]", out / "fig08_theta_bang_bang.png"))
        paths.append(_panels(BANG_BANG, data, _derived("delta_theta", "Δθ"), "Fig 9: Δθ = θ_flexible − θ_rigid",
                             "Δθ [rad]", out / "fig09_delta_theta.png"))
        paths.append(_panels(BANG_BANG, data, _flex_rigid("payload.phi"), 
                             "Fig 10: φ, bang-bang" + _estimated(folder, BANG_BANG, "payload.phi"),
                             "φ [rad]", out / "fig10_phi_bang_bang.png"))
        paths.append(_panels(BANG_BANG, data, _derived("delta_phi", "Δφ"), "Fig 11: Δφ = φ_flexible − φ_rigid",
                             "Δφ [rad]", out / "fig11_delta_phi.png"))
        statics = {c: _static_midpoint(float(data[c]["flexible"]["payload.x_T"][-1])) for c in BANG_BANG}
        paths.append(_overlay(BANG_BANG, data, "frame.cp_v", "Fig 12: vertical displacement of c_p, bang-bang\n"
                              "(thin lines: static displacement, trolley and payload at their final x_T)"
                              + _estimated(folder, BANG_BANG, "frame.cp_v"),
                              "v(c_p) [m]", out / "fig12_midpoint_bang_bang.png", statics))
    if all((folder / c / "results.csv").exists() for c in HARMONIC):
        data = {c: _load(folder, c) for c in HARMONIC}
        paths.append(_panels(HARMONIC, data, _derived_force(), "Fig 13: harmonic input force", "f [N]",
                             out / "fig13_harmonic_force.png"))
        paths.append(_panels(HARMONIC, data, _flex_rigid("payload.theta"), 
                             "Fig 14: θ, harmonic" + _estimated(folder, HARMONIC, "payload.theta"),
                             "θ [rad]", out / "fig14_theta_harmonic.png"))
        paths.append(_panels(HARMONIC, data, _flex_rigid("payload.phi"), 
                             "Fig 15: φ, harmonic" + _estimated(folder, HARMONIC, "payload.phi"),
                             "φ [rad]", out / "fig15_phi_harmonic.png"))
        paths.append(_overlay(HARMONIC, data, "frame.cp_v", "Fig 16: vertical displacement of c_p, harmonic"
                              + _estimated(folder, HARMONIC, "frame.cp_v"),
                              "v(c_p) [m]", out / "fig16_midpoint_harmonic.png"))
    table = _error_table(folder, out)
    if table:
        paths.append(table)
    for p in paths:
        log(f"wrote {p}")
    return paths


def _error_table(folder, out):
    """coupling-errors.md: per case, the estimated coupling error (run --estimate-error) of θ,
    φ and c_p at the step used, and the step that would give 1 % for a first-order scheme
    (h · 1 % / e, the largest ladder step 5 ms / 2^k below it); None without estimates."""
    import json
    import math
    rows = []
    for case in ("msd-pendulum", *BANG_BANG, *HARMONIC):
        summary = Path(folder) / case / "summary.json"
        entry = json.loads(summary.read_text()).get("error_estimate", {}) if summary.exists() else {}
        if "variables" not in entry:
            continue
        h, cells, worst = entry["step"], [], 0.0
        for v in ("payload.theta", "payload.phi", "frame.cp_v", "cart.x", "pendulum.theta"):
            e = entry["variables"].get(v)
            if e is not None:
                cells.append(f"{v} {100 * e['relative']:.2g} %")
                worst = max(worst, e["relative"])
        needed = h if worst <= 0.01 else h / 2 ** math.ceil(math.log2(worst / 0.01))
        rows.append(f"| {case} | {h * 1e3:g} | {', '.join(cells)} | {needed * 1e3:g} |")
    if not rows:
        return None
    path = Path(out) / "coupling-errors.md"
    path.write_text("# Estimated coupling error of the paper's cases\n\n"
                    "From `run --estimate-error`: 2 |y(h) − y(h/2)| over the whole run, relative to max |y| "
                    "(after a buffer contact its timing dominates). The step for 1 % assumes first order.\n\n"
                    "| case | step used [ms] | estimated error | step for 1 % [ms] |\n|---|---|---|---|\n"
                    + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _derived_force():
    def draw(ax, runs):
        ax.plot(runs["flexible"]["time"], runs["flexible"]["payload.f_drive"], lw=1, label="f_drive")
    return draw
