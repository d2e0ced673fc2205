"""gantry-cosim bench: where the time goes, measured in one run (ratios, not absolute times).

Cases, each in a fresh process (so peak memory is its own), for the 20 s bang-bang 12 m
flexible scenario at 5 ms:
  (a) the two FMUs under the master (Jacobi, Gauss–Seidel),
  (b) the same models called directly with the same exchange (gantry_cosim.direct),
  (c) the monolithic reference (exchange iterated to convergence every step).
Then the frame's cost per step against mesh size, and a 5-step validation ladder run serially
and on two processes.
"""
import json
import multiprocessing
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .references import parameter_values

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper" / "bang-bang-12m.toml"
MESHES = ((24, 8), (48, 16), (96, 32), (192, 64), (400, 150))


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _fmu_case(algorithm, stop):
    from cosim_master import load_scenario, run_scenario
    result = run_scenario(load_scenario(SCENARIO, algorithm=algorithm, stop=stop), runs=["base"])["base"]
    if not result.completed:
        raise RuntimeError(result.error)
    return {"stepping_s": result.stepping_time, "steps": result.steps, "peak_mb": _peak_mb()}


def _values(algorithm):
    from cosim_master import load_scenario
    scenario = load_scenario(SCENARIO, algorithm=algorithm)
    return parameter_values(scenario, "FlexibleFrame")[1], parameter_values(scenario, "TrolleyPayload")[1]


def _direct_case(algorithm, stop):
    from crane_frame import frame_from_parameters
    from crane_payload import unit_from_parameters

    from .direct import DirectCrane
    fv, pv = _values(algorithm)
    crane = DirectCrane(frame_from_parameters(fv), unit_from_parameters(pv), algorithm)
    wall, steps = crane.run(0.005, stop)
    return {"stepping_s": wall, "steps": steps, "frame_s": crane.frame_time, "payload_s": crane.payload_time,
            "peak_mb": _peak_mb()}


def _monolithic_case(stop):
    from .monolithic import MonolithicCrane
    fv, pv = _values("iterative")
    crane = MonolithicCrane(fv, pv)
    n = int(round(stop / 0.005))
    started = time.perf_counter()
    for k in range(n):
        crane.step(k * 0.005, 0.005)
    return {"stepping_s": time.perf_counter() - started, "steps": n, "iterations": crane.iterations,
            "peak_mb": _peak_mb()}


def _mesh_case(n_girder, n_leg, steps=300):
    import numpy as np
    from crane_frame import FrameModel, GantryGeometry
    started = time.perf_counter()
    model = FrameModel(GantryGeometry(n_girder=n_girder, n_leg=n_leg).mesh(), m_T=50.0)
    setup = time.perf_counter() - started
    state = model.initial_state(6.0, 0.0, 0.0, np.array([0.0, -1.2e4, 0.0]))
    stiffness, reference = np.diag([1e3, 2.5e5, 1e4]), model.trolley_point(state, 6.0, 0.0).s
    per_step = float("inf")
    for _ in range(3):                            # fastest of three blocks (a shared, noisy machine)
        started = time.perf_counter()
        for k in range(steps):
            state, _ = model.step(state, 0.005, 6.0 + 1e-3 * k, 0.2, 0.0, (10.0, -1.2e4, 5.0), stiffness, reference)
        per_step = min(per_step, (time.perf_counter() - started) / steps)
    return {"elements": n_girder + 4 * n_leg, "dofs": model.n_modes, "setup_s": setup, "step_us": per_step * 1e6,
            "peak_mb": _peak_mb()}


def _isolated(fn, *args):
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def benchmark(stop=20.0, meshes=MESHES, ladder=True, repeats=3, log=print):
    """Run every case; returns the report dict. The FMU and direct cases are interleaved and
    repeated ``repeats`` times; each keeps its fastest repeat (this machine is shared and noisy,
    the minimum is the least disturbed measurement), and the spread is reported."""
    report = {"scenario": str(SCENARIO), "simulated_s": stop, "step_s": 0.005, "repeats": repeats}
    cases = (("fmu_jacobi", _fmu_case, ("jacobi", stop)), ("direct_jacobi", _direct_case, ("jacobi", stop)),
             ("fmu_gauss_seidel", _fmu_case, ("gauss-seidel", stop)),
             ("direct_gauss_seidel", _direct_case, ("gauss-seidel", stop)))
    samples = {name: [] for name, _, _ in cases}
    for repeat in range(repeats):
        for name, fn, args in cases:
            log(f"  {name} (repeat {repeat + 1}/{repeats}) ...")
            samples[name].append(_isolated(fn, *args))
    for name, runs in samples.items():
        best = min(runs, key=lambda c: c["stepping_s"])
        best["stepping_s_all"] = [c["stepping_s"] for c in runs]
        report[name] = best
    log("  monolithic ...")
    report["monolithic"] = _isolated(_monolithic_case, stop)
    for name in ("fmu_jacobi", "fmu_gauss_seidel", "direct_jacobi", "direct_gauss_seidel", "monolithic"):
        case = report[name]
        case["real_time_factor"] = stop / case["stepping_s"]
        case["per_step_us"] = case["stepping_s"] / case["steps"] * 1e6
    for algo in ("jacobi", "gauss_seidel"):
        a, b = report[f"fmu_{algo}"], report[f"direct_{algo}"]
        frame_us = b["frame_s"] / b["steps"] * 1e6
        payload_us = b["payload_s"] / b["steps"] * 1e6
        report[f"split_{algo}"] = {"frame_us": frame_us, "payload_us": payload_us,
                                  "direct_exchange_us": b["per_step_us"] - frame_us - payload_us,
                                  "master_and_fmi_overhead_us": a["per_step_us"] - frame_us - payload_us,
                                  "ratio_fmu_over_direct": a["stepping_s"] / b["stepping_s"]}
    report["meshes"] = []
    for n_girder, n_leg in meshes:
        log(f"  frame mesh {n_girder} girder + 4 × {n_leg} leg elements ...")
        report["meshes"].append(_isolated(_mesh_case, n_girder, n_leg))
    if ladder:
        log("  validation ladder, serial and parallel ...")
        report["ladder"] = _ladder()
    return report


def _ladder():
    from cosim_master.validation import Variant, run_ladder
    steps = (0.01, 0.005, 0.004, 0.0025, 0.002)
    out = {}
    for processes in (1, 2):
        _, _, wall = run_ladder(SCENARIO, steps, [Variant("gauss-seidel")], stop=20.0, processes=processes)
        out[f"processes_{processes}_s"] = wall
    out["speedup"] = out["processes_1_s"] / out["processes_2_s"]
    out["steps"] = list(steps)
    return out


def markdown(report):
    lines = [f"# Benchmark: {Path(report['scenario']).stem}, {report['simulated_s']:g} s at "
             f"{report['step_s'] * 1e3:g} ms", "",
             "| case | stepping [s] | real-time factor | per step [µs] | peak memory [MB] |", "|---|---|---|---|---|"]
    for name in ("fmu_jacobi", "fmu_gauss_seidel", "direct_jacobi", "direct_gauss_seidel", "monolithic"):
        c = report[name]
        lines.append(f"| {name} | {c['stepping_s']:.3f} | {c['real_time_factor']:.0f}× | {c['per_step_us']:.1f} | "
                     f"{c['peak_mb']:.0f} |")
    lines += ["", "| algorithm | frame [µs/step] | payload [µs/step] | master + FMI overhead [µs/step] | (a)/(b) |",
              "|---|---|---|---|---|"]
    for algo in ("jacobi", "gauss_seidel"):
        s = report[f"split_{algo}"]
        lines.append(f"| {algo} | {s['frame_us']:.1f} | {s['payload_us']:.1f} | {s['master_and_fmi_overhead_us']:.1f} | "
                     f"{s['ratio_fmu_over_direct']:.2f} |")
    lines += ["", "| elements | DOFs | setup [s] | frame step [µs] | µs per element |", "|---|---|---|---|---|"]
    for m in report["meshes"]:
        lines.append(f"| {m['elements']} | {m['dofs']} | {m['setup_s']:.2f} | {m['step_us']:.1f} | "
                     f"{m['step_us'] / m['elements']:.3f} |")
    if "ladder" in report:
        lad = report["ladder"]
        lines += ["", f"Validation ladder ({len(lad['steps'])} steps, 20 s each): {lad['processes_1_s']:.1f} s on one "
                  f"process, {lad['processes_2_s']:.1f} s on two ({lad['speedup']:.2f}× faster)."]
    return "\n".join(lines) + "\n"


def main_bench(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshes = MESHES if not args.quick else MESHES[:2]
    report = benchmark(stop=args.stop, meshes=meshes, ladder=not args.quick)
    (out / "bench.json").write_text(json.dumps(report, indent=1))
    text = markdown(report)
    (out / "bench.md").write_text(text)
    print(text)
    print(f"written: {out / 'bench.json'}, {out / 'bench.md'}")
    return 0
