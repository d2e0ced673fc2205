"""The benchmark's report: bench.md (tables, the targets) and bench.png."""
from pathlib import Path

CASES = {
    "master_gauss_seidel": "native FMUs under this master, Gauss–Seidel",
    "master_pythonfmu_gauss_seidel": "pythonfmu builds under this master, Gauss–Seidel",
    "c_host_gauss_seidel": "native FMUs in the plain C host, Gauss–Seidel",
    "master_python_gauss_seidel": "native FMUs, the master's step loop in Python",
    "raw_gauss_seidel": "native FMUs, bare fmpy loop, Gauss–Seidel",
    "master_jacobi": "native FMUs under this master, Jacobi",
    "master_steel_rope": "native FMUs under this master, Gauss–Seidel, a 1e8 N/m rope with 200 kg",
    "master_heavy_swing": "native FMUs under this master, Gauss–Seidel, 5000 kg on 0.5 m",
    "ecos_jacobi": "ecos on the exported SSP, Jacobi",
    "libcosim_jacobi": "libcosim on the exported SSP, Jacobi",
    "direct_compiled": "Python models called directly, compiled steps",
    "direct_numpy": "Python models called directly, numpy reference",
}


def _targets(report):
    d, c = report["derived"], report["cases"]
    rows = [("through the FMUs, default mesh, 5 ms", "≥ 100× real time (issue), ≥ 50× (notes)",
             f"{c['master_gauss_seidel']['real_time_factor']:.0f}×"),
            ("master + FMI overhead per step (master − the plain C host, same native FMUs)", "≤ 20 µs (notes)",
             f"{d['master_and_fmi_us']:.1f} µs"),
            ("this master's own cost per step (master − bare fmpy loop)", "≤ 10 µs",
             f"{d['master_own_us']:.1f} µs (step loop in Python: {d['python_loop_own_us']:.1f} µs)")]
    rows.append(("pythonfmu builds ÷ native FMUs, this master", "≥ 6",
                 f"{d['pythonfmu_over_native']:.2f} ({c['master_pythonfmu_gauss_seidel']['real_time_factor']:.0f}× "
                 f"against {c['master_gauss_seidel']['real_time_factor']:.0f}× real time)"))
    rows.append(("a steel rope (1e8 N/m, 200 kg: four internal RK4 steps per pass) ÷ the paper's cable",
                 "reported", f"{d['steel_rope_over_paper_cable']:.2f} "
                 f"({c['master_steel_rope']['real_time_factor']:.0f}× real time)"))
    rows.append(("5000 kg on 0.5 m (the swing with the trolley: three internal RK4 steps per pass) "
                 "÷ the paper's cable", "reported", f"{d['heavy_swing_over_paper_cable']:.2f} "
                 f"({c['master_heavy_swing']['real_time_factor']:.0f}× real time)"))
    if "master_over_c_host" in d:
        rows.append(("this master ÷ the plain C host, same native FMUs", "≤ 1.3",
                     f"{d['master_over_c_host']:.2f} (C host {c['c_host_gauss_seidel']['real_time_factor']:.0f}× "
                     "real time)"))
    if "master_over_ecos" in d:
        rows.append(("this master's time ÷ ecos's, same SSP, Jacobi", "≤ 1", f"{d['master_over_ecos']:.2f}"))
    if "libcosim_over_master" in d:
        rows.append(("libcosim's time ÷ this master's, same SSP, Jacobi", "≥ 1.2", f"{d['libcosim_over_master']:.2f}"))
    for case in report.get("set_up", []):
        bound = "≤ 0.2 s" if case["elements"] < 100 else "≤ 3 s"
        got = f"{case['set_up_s']:.3f} s" if "refused" not in case else f"refused: {case['refused'][:90]}"
        rows.append((f"native frame set-up (instantiate to end of initialisation), {case['elements']} elements, "
                     f"n_modes = {case['n_modes']}", bound, got))
    reduced = [m for m in report["meshes"] if m["elements"] >= 1000 and m["n_modes"]]
    if reduced:
        rows.append(("frame step, 1000-element mesh, reduced frame", "≤ 30 µs",
                     ", ".join(f"{m['step_us']:.1f} µs (N = {m['n_modes']})" for m in reduced)))
    if len(report["memory"]) > 1:
        peaks = [m["peak_mb"] for m in report["memory"]]
        rows.append(("peak RSS streaming to disk, against stop time", "within 10 %",
                     f"{min(peaks):.1f}–{max(peaks):.1f} MB ({100 * (max(peaks) / min(peaks) - 1):.1f} %)"))
    return rows


def markdown(report: dict) -> str:
    stop, h = report["simulated_s"], report["step_s"]
    lines = [f"# Benchmark: {Path(report['scenario']).stem}, {stop:g} s at {h * 1e3:g} ms",
             "", f"Every case in a fresh process pinned to core {report['core']}, interleaved, fastest of "
             f"{report['repeats']}; compiled steps: {'built' if report['compiled'] else 'not available (no C compiler)'}.",
             "", "| case | stepping [s] | real-time factor | per step [µs] | peak memory [MB] | all repeats [s] |",
             "|---|---|---|---|---|---|"]
    for name, case in report["cases"].items():
        lines.append(f"| {CASES[name]} | {case['stepping_s']:.3f} | {case['real_time_factor']:.0f}× | "
                     f"{case['per_step_us']:.1f} | {case['peak_mb']:.0f} | "
                     f"{', '.join(f'{s:.3f}' for s in case['stepping_s_all'])} |")
    d = report["derived"]
    lines += ["", f"Per step: frame {d['frame_us']:.1f} µs, payload {d['payload_us']:.1f} µs (compiled, called "
              f"directly); the FMUs under the master take {d['master_over_physics']:.2f}× the direct run."]
    if d["numpy_over_compiled"]:
        lines.append(f"The numpy/Python reference is {d['numpy_over_compiled']:.2f}× slower than the compiled steps.")
    lines += ["", "| measure | target | measured |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in _targets(report)]
    lines += ["", "| elements | DOFs | modes | step | setup [s] | frame step [µs] |", "|---|---|---|---|---|---|"]
    for m in report["meshes"]:
        kind = "numpy" if not m["compiled"] else ("compiled" if not m["n_modes"] else "compiled, reduced")
        lines.append(f"| {m['elements']} | {m['dofs']} | {m['modes']} | {kind} | {m['setup_s']:.2f} | "
                     f"{m['step_us']:.1f} |")
    if report["reduced"]:
        lines += ["", "Reduced frame against the full one (direct coupled run, compiled): largest difference over "
                  "the run ÷ the full run's range, and the energy balance |E − E0 − W|.", "",
                  "| elements | modes kept | θ | c_p (v) | max energy error [J] | frame step [µs] |",
                  "|---|---|---|---|---|---|"]
        for r in report["reduced"]:
            kept = "all (reference)" if not r["n_modes"] else str(r["n_modes"])
            lines.append(f"| {r['elements']} | {kept} | {r['theta_rel']:.2e} | {r['cp_rel']:.2e} | "
                         f"{r['energy_error_J']:.3f} | {r['frame_us']:.1f} |")
    if report["memory"]:
        lines += ["", "| stop time [s] | steps | peak RSS [MB] |", "|---|---|---|"]
        lines += [f"| {m['stop_s']:g} | {m['steps']} | {m['peak_mb']:.1f} |" for m in report["memory"]]
    if "ladder" in report:
        lad = report["ladder"]
        lines += ["", f"Validation ladder ({len(lad['steps'])} steps, 20 s each): {lad['processes_1_s']:.1f} s on one "
                  f"process, {lad['processes_2_s']:.1f} s on two ({lad['speedup']:.2f}× faster)."]
    return "\n".join(lines) + "\n"


def figure(report: dict, path: Path) -> None:
    """Per-step cost of each case, and the frame's step against mesh size."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    names = list(report["cases"])
    left.barh([CASES[n] for n in names], [report["cases"][n]["per_step_us"] for n in names], color="tab:blue")
    left.invert_yaxis()
    left.set_xlabel("µs per communication step (fastest repeat)")
    left.set_title(f"{Path(report['scenario']).stem}, {report['step_s'] * 1e3:g} ms, pinned to one core")
    groups = {}
    for m in report["meshes"]:
        label = "numpy, all modes" if not m["compiled"] else (
            "compiled, all modes" if not m["n_modes"] else f"compiled, {m['n_modes']} modes + static correction")
        groups.setdefault(label, []).append((m["elements"], m["step_us"]))
    for label, points in groups.items():
        points.sort()
        right.loglog(*zip(*points), "o-", label=label)
    right.set_xlabel("frame elements")
    right.set_ylabel("frame step [µs]")
    right.set_title("frame step against mesh size")
    right.legend(fontsize=8)
    right.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
