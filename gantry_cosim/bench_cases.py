"""The benchmark's cases, each run in a fresh process pinned to one core (gantry_cosim.bench).

Every case steps the 20 s, 12 m bang-bang flexible scenario at 5 ms (or the time given) and
returns its stepping wall time [s], the steps and its peak memory [MB]:
  master       the two FMUs under this master (the product path, recording included), its
               step loop compiled (master/cosim_master/running/core.c) or in Python;
  raw          the same FMUs and the same exchange in a bare loop of fmpy's raw FMI calls;
  c_host       the native FMUs in the plain C host (gantry_cosim/fmi_host.c): the floor of any host;
  direct       the same models called in-process, compiled steps or numpy (gantry_cosim.direct);
  ecos, libcosim  the exported SSP (Jacobi) in those engines, stepping only.
"""
import copy
import ctypes
import os
import resource
import time
from pathlib import Path

SCENARIO_NAME = "bang-bang-12m"
SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper" / f"{SCENARIO_NAME}.toml"


def pin(core: int = 0) -> None:
    """This process, and the threads it starts, on one core; numpy single-threaded."""
    os.sched_setaffinity(0, {core})


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def built_fmus() -> Path:
    """The folder of the native FMUs the benchmark runs: $COSIM_FMU_DIR (a test session's), else
    the repository's build/fmus."""
    from cosim_master.scenario.reader import FMU_DIR_VARIABLE
    return Path(os.environ.get(FMU_DIR_VARIABLE) or Path(__file__).resolve().parent.parent / "build" / "fmus")


# a steel rope the communication step does not resolve (ω H = 3.5 at 5 ms): the payload's four
# internal RK4 steps per pass (docs/model.md §3) instead of the paper's cable's one
STEEL_ROPE = {"payload.k": 1e8, "payload.m_p": 200.0, "payload.l_p": 0.5}
# the fastest swing of the rope range, 5000 kg on 0.5 m under the 50 kg trolley (44.5 rad/s): three
# internal RK4 steps per pass resolve it (ω h ≤ 0.1, docs/model.md §3) instead of the paper's one
HEAVY_SWING = {"payload.m_p": 5000.0, "payload.l_p": 0.5}


def bench_scenario(algorithm: str, stop: float, fmus: str | None = None, settings: dict | None = None) -> object:
    """The benchmark's scenario, recording the paper's columns (the girder stations the
    animation needs left out, so the figures compare with earlier rounds'; recording them costs
    docs/performance.md's "recording the girder's shape"); ``fmus``: a folder to take its FMUs
    from (the pythonfmu builds); ``settings``: parameter overrides ("instance.variable": value)."""
    from cosim_master import load_scenario, parse_scenario
    from cosim_master.scenario.reader import FMU_DIR_VARIABLE

    if fmus:
        os.environ[FMU_DIR_VARIABLE] = str(fmus)
    scenario = load_scenario(SCENARIO, algorithm=algorithm, stop=stop, settings=settings)
    raw = copy.deepcopy(scenario.raw)
    raw["output"]["variables"] = [v for v in raw["output"]["variables"] if ".girder_" not in v]
    return parse_scenario(raw, scenario.source)


def master(algorithm: str, stop: float, compiled: bool = True, fmus: str | None = None,
           settings: dict | None = None) -> dict:
    """``compiled``: the step loop in the compiled core (master/cosim_master/running/core.py), else in Python;
    ``fmus``: the folder of the FMUs (default: the scenario's, the native builds); ``settings``:
    parameter overrides."""
    from cosim_master import run
    pin()
    result = run(bench_scenario(algorithm, stop, fmus, settings), "base", compiled=compiled)
    if not result.completed:
        raise RuntimeError(result.error)
    return {"stepping_s": result.stepping_time, "steps": result.steps, "peak_mb": peak_mb()}


def raw(stop: float) -> dict:
    """Gauss–Seidel in the master's order, inputs held, the master's reads (coupling and
    recorded outputs in one getReal per FMU), nothing else: the floor a Python host on fmpy
    can reach with these FMUs."""
    from cosim_master.running.session import initialized, recorded_reader
    pin()
    scenario = bench_scenario("gauss-seidel", stop)
    h = scenario.simulation.step
    with initialized(scenario) as system:
        recorded_reader(system.slaves, scenario.outputs, system)
        buffers = {name: refs.buffer for name, refs in system.output_refs.items()}
        plan = []
        for name in system.order:
            slave, inputs, out = system.slaves[name], system.input_refs[name], system.output_refs.get(name)
            get, set_, step = slave._raw
            sources = [(buffers[src], int(i)) for src, index, _, _ in system.feeds[name] for i in index]
            plan.append((slave._component, get, set_, step, inputs.vr, inputs.n, inputs.buffer, sources,
                         out.vr if out else None, out.n if out else 0, out.buffer if out else None))
            if out is not None:
                slave.get_real(out)
        n = int(round(stop / h))
        started = time.perf_counter()
        for k in range(n):
            t = k * h
            for component, get, set_, step, ivr, ni, ibuf, sources, ovr, no, obuf in plan:
                for i, (source, j) in enumerate(sources):
                    ibuf[i] = source[j]
                if set_(component, ivr, ni, ibuf) > 1 or step(component, t, h, 1) > 1:
                    raise RuntimeError(f"an FMU refused the step at t = {t:g} s")
                if ovr is not None and get(component, ovr, no, obuf) > 1:
                    raise RuntimeError(f"getReal failed at t = {t:g} s")
        wall = time.perf_counter() - started
    return {"stepping_s": wall, "steps": n, "peak_mb": peak_mb()}


def direct(stop: float, libraries: dict | None) -> dict:
    """The models in-process with the FMUs' exchange; ``libraries``: {"frame": path,
    "payload": path} of the compiled steps, None for the numpy/Python reference."""
    from crane_frame import frame_from_parameters
    from crane_frame import kernel as frame_kernel
    from crane_payload import kernel as payload_kernel
    from crane_payload import payload_from_parameters

    from .crane import DirectCrane
    from .references import parameter_values
    pin()
    scenario = bench_scenario("gauss-seidel", stop)
    frame_values = parameter_values(scenario, "FlexibleFrame")[1]
    payload_values = parameter_values(scenario, "TrolleyPayload")[1]
    frame_library = frame_kernel.declare(ctypes.PyDLL(libraries["frame"])) if libraries else None
    payload_library = payload_kernel.declare(ctypes.PyDLL(libraries["payload"])) if libraries else None
    crane = DirectCrane(frame_from_parameters(frame_values, frame_library),
                        payload_from_parameters(payload_values, payload_library), "gauss-seidel")
    wall, steps = crane.run(scenario.simulation.step, stop)
    return {"stepping_s": wall, "steps": steps, "frame_s": crane.frame_time, "payload_s": crane.payload_time,
            "peak_mb": peak_mb()}


def ecos(ssp: str, stop: float, step: float) -> dict:
    from cosim_master.interop.engines import scratch_tmpdir
    from ecospy.EcosSimulation import EcosSimulation
    pin()
    n = int(round(stop / step))
    with scratch_tmpdir(), EcosSimulation(ssp_path=ssp, step_size=step) as sim:
        sim.init(parameter_set="scenario")
        started = time.perf_counter()
        sim.step(n)
        wall = time.perf_counter() - started
        sim.terminate()
    return {"stepping_s": wall, "steps": n, "peak_mb": peak_mb()}


def libcosim(ssp: str, stop: float, step: float) -> dict:
    from libcosimpy.CosimExecution import CosimExecution
    pin()
    n = int(round(stop / step))
    execution = CosimExecution.from_ssp_file(ssp_path=ssp, step_size=int(round(step * 1e9)))
    started = time.perf_counter()
    if not execution.step(n):
        raise RuntimeError("libcosim failed to step")
    return {"stepping_s": time.perf_counter() - started, "steps": n, "peak_mb": peak_mb()}


def streaming(stop: float, folder: str) -> dict:
    """The master streaming its rows to ``folder`` (the CLI's run): peak memory against stop time."""
    from cosim_master import run
    pin()
    result = run(bench_scenario("gauss-seidel", stop), "base", folder=folder)
    if not result.completed:
        raise RuntimeError(result.error)
    return {"stepping_s": result.stepping_time, "steps": result.steps, "peak_mb": peak_mb()}


def mesh(n_girder: int, n_leg: int, variants: tuple, frame_library: str | None, steps: int = 300) -> list:
    """The frame's step [µs] on one mesh: ``variants`` of (n_modes, compiled)."""
    import numpy as np
    from crane_frame import FrameModel, GantryGeometry, riding_load
    from crane_frame import kernel as frame_kernel
    pin()
    library = frame_kernel.declare(ctypes.PyDLL(frame_library)) if frame_library else None
    geometry_mesh = GantryGeometry(n_girder=n_girder, n_leg=n_leg).mesh()
    out = []
    for n_modes, compiled in variants:
        started = time.perf_counter()
        model = FrameModel(geometry_mesh, m_T=50.0, n_modes=n_modes, library=library if compiled else None)
        setup = time.perf_counter() - started
        state = model.initial_state(6.0, 0.0, 0.0, np.array([0.0, -1.2e4, 0.0]))
        stiffness, reference = riding_load(2.5e5, 0.0, 1e4, model.girder_point(state, 6.0, 0.0).s[1], 0.0)
        best = float("inf")
        for _ in range(3):                     # fastest of three blocks (a shared, noisy machine)
            started = time.perf_counter()
            for k in range(steps):
                state, _ = model.step(state, 0.005, 6.0 + 1e-3 * k, 0.2, 0.0, (10.0, -1.2e4, 5.0), stiffness,
                                      reference)
            best = min(best, (time.perf_counter() - started) / steps)
        out.append({"elements": n_girder + 4 * n_leg, "dofs": int(model.matrices.K.shape[0]), "n_modes": n_modes,
                    "modes": model.n_modes, "compiled": compiled, "setup_s": setup, "step_us": best * 1e6})
    return out


def reduced_accuracy(n_girder: int, n_leg: int, counts: tuple, libraries: dict, stop: float) -> list:
    """θ, c_p and the energy balance of the reduced frames against the full one, in the
    direct coupled run of the scenario (compiled steps)."""
    import numpy as np
    from crane_frame import frame_from_parameters
    from crane_frame import kernel as frame_kernel
    from crane_payload import kernel as payload_kernel
    from crane_payload import payload_from_parameters

    from .crane import DirectCrane
    from .references import parameter_values
    pin()
    scenario = bench_scenario("gauss-seidel", stop)
    frame_values = dict(parameter_values(scenario, "FlexibleFrame")[1], n_girder=n_girder, n_leg=n_leg)
    payload_values = parameter_values(scenario, "TrolleyPayload")[1]
    frame_library = frame_kernel.declare(ctypes.PyDLL(libraries["frame"]))
    payload_library = payload_kernel.declare(ctypes.PyDLL(libraries["payload"]))
    h = scenario.simulation.step

    def history(n_modes):
        frame = frame_from_parameters(dict(frame_values, n_modes=n_modes), frame_library)
        crane = DirectCrane(frame, payload_from_parameters(payload_values, payload_library), "gauss-seidel")
        rows = []
        for k in range(int(round(stop / h))):
            crane.step(k * h, h)
            rows.append((crane.payload.y[1], frame.midpoint(crane.state)[1], crane.energy_error()))
        return np.array(rows), crane.frame_time / len(rows) * 1e6

    full, full_us = history(0)
    out = [{"elements": n_girder + 4 * n_leg, "n_modes": 0, "theta_rel": 0.0, "cp_rel": 0.0,
            "energy_error_J": float(np.max(np.abs(full[:, 2]))), "frame_us": full_us}]
    for count in counts:
        rows, us = history(count)
        out.append({"elements": n_girder + 4 * n_leg, "n_modes": count,
                    "theta_rel": float(np.max(np.abs(rows[:, 0] - full[:, 0])) / np.max(np.abs(full[:, 0]))),
                    "cp_rel": float(np.max(np.abs(rows[:, 1] - full[:, 1])) / np.max(np.abs(full[:, 1]))),
                    "energy_error_J": float(np.max(np.abs(rows[:, 2]))), "frame_us": us})
    return out


def c_host(stop: float, program: str, folder: str) -> dict:
    """Gauss–Seidel in the scenario's order through the C host; its own clock around the steps."""
    from .fmi_host import run_host
    pin()
    steps, seconds, _ = run_host(program, bench_scenario("gauss-seidel", stop), [], folder)
    return {"stepping_s": seconds, "steps": steps, "peak_mb": 0.0}


def set_up(n_girder: int, n_leg: int, n_modes: int, fmus: str | None = None) -> dict:
    """Instantiate to the end of initialisation of a frame FMU (native unless ``fmus``) [s]."""
    from cosim_master import SlaveError
    from cosim_master.fmi.fmi2_slave import FmuSlave

    pin()
    path = (Path(fmus) if fmus else built_fmus()) / "FlexibleFrame.fmu"
    out = {"elements": n_girder + 4 * n_leg, "n_modes": n_modes}
    start = time.perf_counter()
    slave = FmuSlave(path, "frame")
    try:
        slave.setup(0.0, 1.0)
        slave.set_start_values({"n_girder": n_girder, "n_leg": n_leg, "n_modes": n_modes}, 0.0)
        slave.enter_initialization(0.0)
        slave.exit_initialization(0.0)
        out["set_up_s"] = time.perf_counter() - start
    except SlaveError as error:
        out["set_up_s"], out["refused"] = float("nan"), str(error)
    slave.close()
    return {**out, "peak_mb": peak_mb()}
