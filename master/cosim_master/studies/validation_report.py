"""A step-size study's report: the result as JSON and Markdown, the recommendation first, and
its figure (errors against the step, the tolerance, the recommended step)."""

import math
from pathlib import Path

from cosim_master.results.folder import atomic_write, strict_json
from cosim_master.results.report import markdown_html, write_study_report
from cosim_master.scenario.model import Scenario
from cosim_master.studies.stability import margin_cell
from cosim_master.studies.validation import ESTIMATE_SAFETY, _by_variant, observed_orders, recommend, richardson


def study_report(scenario: Scenario, runs: list, variables: list, tolerance: float, reference_info: dict,
                 wall_time: float, serial_time: float, folder: Path, until: float | None = None) -> dict:
    """Write study.json, study.md and study.png into ``folder``; returns the JSON dict."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    orders = observed_orders(runs, variables)
    estimates = richardson(runs, variables, until)
    per_variant, cheapest = recommend(runs, variables, tolerance)
    table = []
    for r in sorted(runs, key=lambda r: (r.variant.label, -r.step)):
        table.append({"algorithm": r.variant.algorithm, "extrapolation": r.variant.extrapolation, "step": r.step,
                      "completed": r.completed, "unstable": r.unstable, "error": r.error,
                      "wall_time_s": r.wall_time, "stepping_time_s": r.stepping_time, "iterations": r.iterations,
                      "rejected_steps": r.rejected, "energy_drift_J": r.energy_drift,
                      "energy_drift_relative": r.energy_relative, "metrics": r.metrics,
                      "long_run": r.long_run, "asymptotic": r.asymptotic,
                      "observed_order": orders.get(r.variant.label, {}).get(r.step, {}),
                      "richardson_error": estimates.get(r.variant.label, {}).get(r.step, {})})
    result = {
        "scenario": scenario.name, "source": str(scenario.source), "tolerance": tolerance,
        "tolerance_meaning": ("max |y - y_ref| <= tol * max |y_ref| for every compared variable"
                              if reference_info.get("step") or reference_info.get("file") else
                              "estimated max error <= tol * max |y| for every compared variable"),
        "variables": variables, "until": until, "window": [scenario.simulation.start,
                                                           until if until is not None else scenario.simulation.stop],
        "reference": reference_info, "runs": table,
        "recommended": {label: (None if r is None else {"step": r.step, "wall_time_s": r.wall_time,
                                                        "energy_drift_J": r.energy_drift,
                                                        "energy_drift_relative": r.energy_relative})
                        for label, r in per_variant.items()},
        "cheapest": None if cheapest is None else {"variant": cheapest.variant.label, "step": cheapest.step,
                                                  "wall_time_s": cheapest.wall_time},
        "wall_time_parallel_s": wall_time, "wall_time_serial_sum_s": serial_time,
    }
    atomic_write(folder / "study.json", strict_json(result))
    markdown = _markdown(result)
    atomic_write(folder / "study.md", markdown)
    _plot(runs, variables, folder / "study.png", tolerance)
    write_study_report(folder, f"Step-size study: {scenario.name}", recommendation(result),
                       [(None, markdown_html(markdown))])
    return result


def recommendation(result: dict) -> str:
    """The study's answer in one sentence: the cheapest scheme and step that meet the tolerance."""
    c = result["cheapest"]
    if c is None:
        return (f"No scheme and step of the ladder meets the tolerance {result['tolerance']:g}: try smaller steps "
                "or another algorithm.")
    others = [f"{label} {rec['step']:g} s" for label, rec in result["recommended"].items()
              if rec is not None and label != c["variant"]]
    return (f"Recommended: {c['variant']} at h = {c['step']:g} s, the cheapest way to meet the tolerance "
            f"{result['tolerance']:g} ({c['wall_time_s']:.2f} s)."
            + (f" Largest steps meeting it with the other schemes: {', '.join(others)}." if others else ""))


def _markdown(result):
    estimated = result["reference"].get("step") is None and not result["reference"].get("file")
    lines = [f"# Step-size study: {result['scenario']}", "",
             f"Tolerance: {result['tolerance']:g} ({result['tolerance_meaning']}"
             + (f", over t ≤ {result['until']:g} s" if result.get("until") is not None else "") + ").",
             f"Reference: {result['reference'].get('description', 'none')}"
             + (f" at h = {result['reference']['step']:g} s" if result['reference'].get('step') else ""), ""]
    if estimated:
        lines += ["**No reference: every error below is an estimate** (≈, Richardson extrapolation from the "
                  "next coarser step, |y(2h) − y(h)| / (2^p − 1) with the observed order p). A step is only "
                  "recommended where the observed order has settled (in [0.5, 4], two neighbouring orders "
                  f"within 0.5) and where {ESTIMATE_SAFETY:g} × the estimate meets the tolerance; \"not settled\" "
                  "marks the others.", ""]
    own = result["reference"].get("own_error")
    if own:
        lines += ["Reference's own error, max |ref(2h) − ref(h)|: "
                  + ", ".join(f"{v} {e:.2e}" for v, e in own.items()), ""]
    head = "| algorithm | step [s] | status | wall [s] | energy drift [J] (relative) | " + \
           " | ".join(f"{v} rel. err / order" for v in result["variables"]) + " |"
    lines += [head, "|" + "---|" * (5 + len(result["variables"]))]
    for r in result["runs"]:
        status = "unstable" if r["unstable"] else ("ok" if r["completed"] else "failed")
        long = r.get("long_run")
        if long is not None and long["verdict"] == "unstable":
            rate = long.get("growth_rate")
            growing = rate is not None and rate > 0          # a stopped run may have no growth rate
            status = (f"unstable over {long['horizon']:g} s" + (f" (growth {rate:.2g}/s)" if growing else "")
                      + (f", stopped at {long['end']:.4g} s" if not long["completed"] else ""))
        elif long is not None and long.get("measure", "energy balance") == "energy balance":
            status += f", stable over {long['horizon']:g} s (ΔE {long['energy_end']:.3g} J, {margin_cell(long)})"
        elif long is not None:
            status += f", no growth over {long['horizon']:g} s ({margin_cell(long)})"
        cells = []
        for v in result["variables"]:
            m = r["metrics"].get(v)
            order = r["observed_order"].get(v)
            mark = "≈" if m is not None and m.get("estimated") else ""
            cells.append("–" if m is None else f"{mark}{m['relative']:.2e}" + (f" / {order:.2f}" if order is not None
                                                                             and math.isfinite(order) else ""))
        if estimated and r["metrics"] and not r.get("asymptotic", True):
            status += ", not settled"
        drift, rel = r["energy_drift_J"], r["energy_drift_relative"]
        drift_text = "–" if drift is None or not math.isfinite(drift) else f"{drift:.3g}"
        if rel is not None and math.isfinite(rel):
            drift_text += f" ({rel:.1e})"
        lines.append(f"| {r['algorithm']} p={r['extrapolation']} | {r['step']:g} | {status} | {r['wall_time_s']:.2f} | "
                     f"{drift_text} | " + " | ".join(cells) + " |")
    start, end = result["window"]
    lines += ["", "## Recommendation", "", f"For t in [{start:g}, {end:g}] s"
              + (" (the scenario's [validation] until; later times are not judged)." if result["until"] is not None
                 else ", the whole run."), ""]
    unstable = {f"{r['algorithm']} (p={r['extrapolation']})" if r["algorithm"] != "adaptive" else "adaptive"
                for r in result["runs"] if r["unstable"]}
    for label, rec in result["recommended"].items():
        reason = ("no step: it is unstable at some step of the ladder and so not robust to refining"
                  if label in unstable else
                  "no step of the ladder meets the tolerance with a settled order" if estimated else
                  "no step of the ladder meets the tolerance")
        lines.append(f"- {label}: " + (reason if rec is None else
                                       f"largest step meeting the tolerance: **{rec['step']:g} s** "
                                       f"(wall time {rec['wall_time_s']:.2f} s)"))
    if result["cheapest"]:
        c = result["cheapest"]
        lines.append(f"\nCheapest way to meet it: **{c['variant']} at {c['step']:g} s** ({c['wall_time_s']:.2f} s).")
    solve = ", including the reference solve" if result["reference"].get("step") else ""
    lines.append(f"\nWall time: {result['wall_time_parallel_s']:.1f} s in parallel processes{solve}; the "
                 f"ladder's runs alone sum to {result['wall_time_serial_sum_s']:.1f} s.")
    return "\n".join(lines) + "\n"


def _plot(runs, variables, path, tolerance):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, items in _by_variant(runs).items():
        good = [r for r in items if r.metrics and not r.unstable]
        if good:
            worst = [max(r.metrics[v]["relative"] for v in variables) for r in good]
            ax1.loglog([r.step for r in good], worst, "o-", label=label)
        finished = [r for r in items if math.isfinite(r.wall_time)]
        ax2.loglog([r.step for r in finished], [r.wall_time for r in finished], "s-", label=label)
    ax1.axhline(tolerance, color="k", lw=0.8, ls="--", label="tolerance")
    ax1.set_xlabel("communication step [s]")
    ax1.set_ylabel("largest relative error over the compared variables")
    ax2.set_xlabel("communication step [s]")
    ax2.set_ylabel("wall time [s]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
