"""gantry-cosim bench: where the time goes, measured in one run (ratios, not absolute times).

Each case (gantry_cosim.bench_cases) runs in a fresh process pinned to core 0; the stepping
cases are interleaved and repeated, and each keeps its fastest repeat: this machine is shared
and noisy, and the least disturbed run is the best estimate of a case's cost. Then the
frame's step against mesh size (full, compiled, reduced), the reduced frame's accuracy, peak
memory against stop time for a run streaming to disk, and a validation ladder serially and
on two processes. Writes bench.json, bench.md and bench.png.
"""
import argparse
import json
import multiprocessing
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Callable

from . import bench_cases as cases
from .bench_report import figure, markdown

MESHES = ((24, 8), (96, 32), (400, 150))          # 56, 224, 1000 elements
SET_UP = ((24, 8, 0), (400, 150, 40))              # the default frame; 1000 elements, 40 modes
REDUCED = (20, 40, 80)


def _isolated(fn, *args):
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def _kernels(folder):
    """The compiled steps built the way build-fmus builds them, into ``folder``."""
    from crane_frame import kernel as frame_kernel
    from crane_payload import kernel as payload_kernel

    from .fmu_builder import compile_kernel
    out = {}
    for name, module in (("frame", frame_kernel), ("payload", payload_kernel)):
        target = Path(folder) / f"{name}.so"
        failed = compile_kernel(module.SOURCE, target)
        if failed:
            return None
        out[name] = str(target)
    return out


def _host(folder):
    """The C host compiled into ``folder``, or None without a C compiler."""
    from .fmi_host import compile_host
    from .native_builder import NativeBuildError
    try:
        return compile_host(Path(folder))
    except NativeBuildError:
        return None


def _engines(ssp, stop, step):
    """The engine cases that can run here: ecos (needs libtbb12) and libcosim."""
    import ctypes.util
    from importlib.util import find_spec
    out = []
    tbb = ctypes.util.find_library("tbb") or Path("/usr/lib/x86_64-linux-gnu/libtbb.so.12").exists()
    if find_spec("ecospy") and tbb:
        out.append(("ecos_jacobi", cases.ecos, (str(ssp), stop, step)))
    if find_spec("libcosimpy"):
        out.append(("libcosim_jacobi", cases.libcosim, (str(ssp), stop, step)))
    return out


def benchmark(stop: float = 20.0, repeats: int = 3, meshes: tuple = MESHES, reduced: tuple = REDUCED,
              memory_stops: tuple = (25.0, 100.0, 400.0), ladder: bool = True, log: Callable = print) -> dict:
    """Run every case; returns the report dict."""
    from cosim_master.interop.export import write_ssp
    report = {"scenario": str(cases.SCENARIO), "simulated_s": stop, "step_s": 0.005, "repeats": repeats, "core": 0}
    with tempfile.TemporaryDirectory() as tmp:
        libraries = _kernels(tmp)
        report["compiled"] = libraries is not None
        ssp = write_ssp(cases.bench_scenario("jacobi", stop), Path(tmp) / "crane.ssp")
        python_fmus = str(cases.built_fmus() / "python")
        stepping = [("master_gauss_seidel", cases.master, ("gauss-seidel", stop)),
                    ("master_pythonfmu_gauss_seidel", cases.master, ("gauss-seidel", stop, True, python_fmus)),
                    ("master_python_gauss_seidel", cases.master, ("gauss-seidel", stop, False)),
                    ("raw_gauss_seidel", cases.raw, (stop,)),
                    ("master_jacobi", cases.master, ("jacobi", stop)),
                    ("master_steel_rope", cases.master, ("gauss-seidel", stop, True, None, cases.STEEL_ROPE)),
                    ("master_heavy_swing", cases.master, ("gauss-seidel", stop, True, None, cases.HEAVY_SWING)),
                    ("direct_numpy", cases.direct, (stop, None))]
        if libraries:
            stepping.append(("direct_compiled", cases.direct, (stop, libraries)))
        stepping += _engines(ssp, stop, 0.005)
        host = _host(tmp)
        if host:
            stepping.append(("c_host_gauss_seidel", cases.c_host, (stop, str(host), tmp)))
        samples = {name: [] for name, _, _ in stepping}
        for repeat in range(repeats):
            for name, fn, args in stepping:
                log(f"  {name} (repeat {repeat + 1}/{repeats}) ...")
                samples[name].append(_isolated(fn, *args))
        report["cases"] = {}
        for name, runs in samples.items():
            best = dict(min(runs, key=lambda c: c["stepping_s"]))
            best["stepping_s_all"] = [c["stepping_s"] for c in runs]
            best["per_step_us"] = best["stepping_s"] / best["steps"] * 1e6
            best["real_time_factor"] = stop / best["stepping_s"]
            report["cases"][name] = best
        report["derived"] = _derived(report["cases"])
        report["set_up"] = []
        for n_girder, n_leg, n_modes in SET_UP:
            log(f"  frame set-up, {n_girder + 4 * n_leg} elements, n_modes = {n_modes} ...")
            report["set_up"].append(min((_isolated(cases.set_up, n_girder, n_leg, n_modes) for _ in range(repeats)),
                                        key=lambda c: c["set_up_s"]))
        report["meshes"] = []
        for n_girder, n_leg in meshes:
            log(f"  frame step, {n_girder + 4 * n_leg} elements ...")
            variants = [(0, False)] + ([(0, True)] + [(n, True) for n in reduced] if libraries else [])
            report["meshes"] += _isolated(cases.mesh, n_girder, n_leg, tuple(variants),
                                          libraries["frame"] if libraries else None)
        report["reduced"] = []
        if libraries and reduced:
            for n_girder, n_leg in dict.fromkeys((meshes[0], meshes[-1])):
                log(f"  reduced frame accuracy, {n_girder + 4 * n_leg} elements ...")
                report["reduced"] += _isolated(cases.reduced_accuracy, n_girder, n_leg, tuple(reduced), libraries, stop)
        report["memory"] = []
        for memory_stop in memory_stops:
            log(f"  streaming run to {memory_stop:g} s ...")
            with tempfile.TemporaryDirectory() as folder:
                report["memory"].append({"stop_s": memory_stop, **_isolated(cases.streaming, memory_stop, folder)})
    if ladder:
        log("  validation ladder, serial and parallel ...")
        report["ladder"] = _ladder()
    return report


def _derived(c):
    """The targets' figures: per-step costs [µs] and ratios."""
    us = {name: case["per_step_us"] for name, case in c.items()}
    out = {"master_own_us": us["master_gauss_seidel"] - us["raw_gauss_seidel"],
           "python_loop_own_us": us["master_python_gauss_seidel"] - us["raw_gauss_seidel"],
           "numpy_over_compiled": us["direct_numpy"] / us["direct_compiled"] if "direct_compiled" in us else None}
    physics = c.get("direct_compiled") or c["direct_numpy"]
    out["frame_us"] = physics["frame_s"] / physics["steps"] * 1e6
    out["payload_us"] = physics["payload_s"] / physics["steps"] * 1e6
    # what this master and the FMI calls add: over the plain C host's time on the same native FMUs
    # (the models called from Python through ctypes are slower than the native FMUs themselves)
    floor = us.get("c_host_gauss_seidel", out["frame_us"] + out["payload_us"])
    out["master_and_fmi_us"] = us["master_gauss_seidel"] - floor
    out["master_over_physics"] = us["master_gauss_seidel"] / physics["per_step_us"]
    out["pythonfmu_over_native"] = us["master_pythonfmu_gauss_seidel"] / us["master_gauss_seidel"]
    out["steel_rope_over_paper_cable"] = us["master_steel_rope"] / us["master_gauss_seidel"]
    out["heavy_swing_over_paper_cable"] = us["master_heavy_swing"] / us["master_gauss_seidel"]
    if "c_host_gauss_seidel" in us:
        out["master_over_c_host"] = us["master_gauss_seidel"] / us["c_host_gauss_seidel"]
    if "ecos_jacobi" in us:
        out["master_over_ecos"] = us["master_jacobi"] / us["ecos_jacobi"]
    if "libcosim_jacobi" in us:
        out["libcosim_over_master"] = us["libcosim_jacobi"] / us["master_jacobi"]
    return out


def _ladder():
    from cosim_master.studies.validation import Variant, run_ladder
    steps = (0.01, 0.005, 0.004, 0.0025, 0.002)
    out = {}
    for processes in (1, 2):
        _, _, wall = run_ladder(cases.SCENARIO, steps, [Variant("gauss-seidel")], stop=20.0, processes=processes)
        out[f"processes_{processes}_s"] = wall
    out["speedup"] = out["processes_1_s"] / out["processes_2_s"]
    out["steps"] = list(steps)
    return out


def main_bench(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        report = benchmark(stop=args.stop, repeats=1, meshes=MESHES[:1], reduced=(20,), memory_stops=(args.stop,),
                           ladder=False)
    else:
        report = benchmark(stop=args.stop)
    (out / "bench.json").write_text(json.dumps(report, indent=1))
    text = markdown(report)
    (out / "bench.md").write_text(text)
    figure(report, out / "bench.png")
    print(text)
    print(f"written: {out / 'bench.json'}, {out / 'bench.md'}, {out / 'bench.png'}")
    return 0
