"""The native FMUs (C, no Python on the host): what they link, their results against the
pythonfmu builds of the same slaves (the readable reference, build/fmus/python/), and a plain C
host that runs them with no co-simulation engine installed."""
import ctypes
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from conftest import REPOSITORY
from cosim_master import load_scenario, parse_scenario, run_scenario
from cosim_master.fmi.unpacked import unpacked
from cosim_master.scenario.reader import FMU_DIR_VARIABLE

pytestmark = pytest.mark.fmu
NAMES = ["FlexibleFrame", "TrolleyPayload", "AntiSwayController", "MassSpringDamper", "Pendulum"]
CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"
CONTROL = REPOSITORY / "scenarios" / "control" / "feedback.toml"


def _binary(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return next((folder / "binaries").glob("*/*.so"))


@pytest.mark.parametrize("name", NAMES)
def test_the_binaries_link_only_libc_and_libm_and_export_only_fmi_functions(fmus, fmus3, name, tmp_path):
    if not (shutil.which("readelf") and shutil.which("nm")):
        pytest.skip("readelf and nm (binutils) are needed to read the binaries")
    for version, path in (("2", fmus[name]), ("3", fmus3[name])):
        root = ElementTree.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
        assert root.find("CoSimulation").get("needsExecutionTool") == "false"
        binary = _binary(path, tmp_path / version)
        dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
        assert set(re.findall(r"Shared library: \[(.+?)\]", dynamic)) <= {"libc.so.6", "libm.so.6"}, dynamic
        undefined = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True,
                                   check=True).stdout
        assert "Py" not in undefined, undefined
        exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                                  check=True).stdout.split()[2::3]
        assert exported and all(s.startswith(f"fmi{version}") for s in exported), exported


def _family(column: str) -> str:
    """The quantity a column is a component of (payload.F_c_x → payload.F_c, frame.R3_y → frame.R,
    frame.girder_w_2 → frame.girder)."""
    return re.sub(r"_[uvwxyz]_?$", "", re.sub(r"\d", "", column))


def deviations(native: np.ndarray, reference: np.ndarray) -> dict:
    """{column: max |native − reference| / scale}: the scale is the column's largest value over
    the run (ISSUE-NOTES: max |a − b| / max |b|), or, for a column that is round-off around an
    exact zero (below 1e-6 of its quantity's largest component, e.g. the girder's lateral
    velocity under a vertical load), that component's."""
    columns = [c for c in reference.dtype.names if c != "time"]
    peak = {c: float(np.max(np.abs(reference[c]))) for c in columns}
    family = {}
    for c in columns:
        family[_family(c)] = max(family.get(_family(c), 0.0), peak[c])
    out = {}
    for c in columns:
        scale = peak[c] if peak[c] >= 1e-6 * family[_family(c)] else family[_family(c)]
        out[c] = float(np.max(np.abs(native[c] - reference[c]))) / scale if scale else 0.0
    return out


def _every_output(path: Path, **overrides):
    """The scenario with every Real output recorded (no [output] table)."""
    scenario = load_scenario(path, **overrides)
    raw = dict(scenario.raw)
    raw.pop("output", None)
    return parse_scenario(raw, scenario.source)


def _pair(monkeypatch, path, **overrides):
    """(native, pythonfmu reference) base-run results of the scenario at ``path``."""
    results = []
    native_folder = os.environ[FMU_DIR_VARIABLE]
    for folder in (native_folder, str(Path(native_folder) / "python")):
        monkeypatch.setenv(FMU_DIR_VARIABLE, folder)
        run = run_scenario(_every_output(path, **overrides), runs=["base"])["base"]
        assert run.completed, run.error
        results.append(run.data)
    monkeypatch.setenv(FMU_DIR_VARIABLE, native_folder)
    assert results[0].shape == results[1].shape
    return results


# The bound, on the payload's and the controller's outputs. The frame's outputs (and
# the payload's echoes of them: its load along x carries m_T a0_x, s_ref the girder's
# displacement, and so do their next_ predictions) are held to 5e-9: the axial components, the slope, the bending moment under the
# trolley and the support forces sum terms 1e3-1e4 times their value (EA u', K_cf q), and the
# reference differs from itself by 2.5e-10 in those columns when numpy's BLAS runs 1 thread
# instead of 2 (closed loop, 25 s); measured native against reference: 1.2e-9 there, 2.8e-9
# over 200 s parked (README, "Native FMUs").
# The payload's dynamic stiffness K_* is a difference quotient of the cable force over a probe
# of 1e-3 m/s² (model.STIFFNESS_PROBE), which changes the force by about 1e-7 of its value: the
# states' 1e-12 differences come out about 1e4 times larger there (measured 7.1e-8, 12 m case).
# Its start sensitivity next_Ks_*, next_Cs_* (model.start_sensitivity) is one of two predicted
# loads over a larger probe, 0.1 m/s², whose difference is a smaller part of them (the payload
# follows the girder partly): measured up to 1.0e-5 (Cs_zz, the lateral damping, 1e-2 N s/m on
# the paper's cable), 1.2e-6 for the Ks; under Jacobi the frame takes them times its girder's
# start offset from the prediction's, so the frame's columns stay within their 5e-9 there.
TOLERANCE, FRAME, STIFFNESS = 1e-10, 5e-9, 1e-6
FRAME_COLUMNS = re.compile(r"frame\..*|payload\.(next_)?(load_x|s_ref_[vw])|payload\.sd_ref_[vw]")
STIFFNESS_COLUMNS = re.compile(r"payload\.K_(yy|yz|zz)")
SENSITIVITY, SENSITIVITY_COLUMNS = 1e-4, re.compile(r"payload\.next_[KC]s_(yy|yz|zz)")


def _check(native, reference, frame=False, looser=None):
    """The deviations, each within its bound (``frame``: every column is the frame's; ``looser``:
    {column: bound} where a case's column is a small difference of large terms)."""
    found = deviations(native, reference)
    bound = {c: STIFFNESS if STIFFNESS_COLUMNS.fullmatch(c) else SENSITIVITY if SENSITIVITY_COLUMNS.fullmatch(c)
             else FRAME if frame or FRAME_COLUMNS.fullmatch(c) else TOLERANCE for c in found}
    bound.update(looser or {})
    assert all(found[c] <= bound[c] for c in found), {c: v for c, v in found.items() if v > bound[c]}
    return found


CASES = {
    "12 m bang-bang": (CRANE, {}),
    "12 m bang-bang, reduced frame": (CRANE, {"settings": {"frame.n_modes": 20}}),
    "200 s parked, zeta = 0": (CRANE, {"stop": 200.0, "settings": {"payload.profile": 0, "payload.x_T0": 6.0}}),
    "steel rope, 5 ms beyond its stretching": (CRANE, {"stop": 20.0, "settings": {
        "payload.profile": 0, "payload.x_T0": 6.0, "payload.k": 1e8, "payload.m_p": 200.0, "payload.l_p": 0.5}}),
    "closed loop": (CONTROL, {}),
    "steel rope under Jacobi (the frame takes the prediction)": (CRANE, {"stop": 20.0, "algorithm": "jacobi", "settings": {
        "payload.profile": 0, "payload.x_T0": 6.0, "payload.k": 1e7}}),
}


# On a 1e8 N/m rope the stretch rate (peak 2.8e-4 m/s) is a difference of the payload's velocity
# terms (0.4 m/s) and its energy (peak 0.074 J) one of terms of 1e3 J: measured 4.1e-13 m/s and
# 7.6e-11 J, 1e-12 and 8e-14 of those terms, 1.5e-9 and 1.0e-9 of the columns' peaks.
# The same on 1e7 N/m under Jacobi: the stretch rate measured 1.9e-10 of its peak.
LOOSER = {"steel rope, 5 ms beyond its stretching": {"payload.delta_d": 1e-8, "payload.energy": 1e-8},
          "steel rope under Jacobi (the frame takes the prediction)": {"payload.delta_d": 1e-9}}


@pytest.mark.parametrize("case", CASES)
def test_the_native_units_give_the_pythonfmu_units_results(monkeypatch, fmus, case):
    path, overrides = CASES[case]
    native, reference = _pair(monkeypatch, path, **overrides)
    found = _check(native, reference, looser=LOOSER.get(case))
    assert len(found) > 40              # every output of every unit was compared


# standalone start values that set each unit moving (the frame's default rests in equilibrium,
# where its rates are round-off around zero)
STANDALONE = {"FlexibleFrame": {"undeformed_start": True, "zeta": 0.01, "load_y": -1.2e4}}
# with no lateral load the standalone frame's lateral slope is round-off on both sides (6e-14 rad,
# the modes' set-ups differing in the last digits): 1.7e-8 of the slopes' largest (3.5e-6)
STANDALONE_LOOSER = {"FlexibleFrame": {"slope_w": 5e-8}}


@pytest.mark.parametrize("name", NAMES)
def test_each_native_unit_standalone_equals_its_reference(fmus, fmus3, name):
    """fmpy's simulate_fmu on each FMU with its default experiment: every output."""
    from fmpy import simulate_fmu
    for built in (fmus, fmus3):
        path = built[name]
        folder = path.parent / "python" if path.parent.name != "fmi3" else path.parent.parent / "python" / "fmi3"
        start = STANDALONE.get(name, {})
        native = simulate_fmu(str(path), output_interval=0.005, start_values=start)
        expected = simulate_fmu(str(folder / path.name), output_interval=0.005, start_values=start)
        assert native.shape == expected.shape
        _check(native, expected, frame=name == "FlexibleFrame", looser=STANDALONE_LOOSER.get(name))


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """gantry_cosim/fmi_host.c compiled with the FMI headers the FMUs ship."""
    from gantry_cosim.fmi_host import compile_host
    from gantry_cosim.native_builder import COMPILER
    if shutil.which(COMPILER) is None:
        pytest.skip("no C compiler")
    return compile_host(tmp_path_factory.mktemp("host"))


def test_a_plain_c_host_runs_the_coupled_12m_case_as_this_master_does(fmus, host, tmp_path):
    """dlopen, the FMI 2.0 functions and an empty environment: the scenario's connections,
    parameters and Gauss–Seidel order (payload first), against this master's run of the case."""
    from gantry_cosim.fmi_host import run_host
    scenario = load_scenario(CRANE)
    master = run_scenario(scenario, runs=["base"])["base"]
    assert master.completed, master.error
    wanted = ["payload.theta", "payload.phi", "payload.x_T", "frame.cp_v", "payload.buffer_work"]
    steps, _, values = run_host(host, scenario, wanted, tmp_path / "plain")
    assert steps == scenario.simulation.steps
    for column in wanted:
        final = master.data[column][-1]
        assert abs(values[column] - final) <= 1e-12 * np.max(np.abs(master.data[column])), (column, values[column])
    _, _, again = run_host(host, scenario, wanted, tmp_path / "state", round_trip=True)
    assert again == values                   # an FMU-state round trip halfway changes nothing


def test_the_units_free_what_they_allocate_and_touch_no_memory_they_do_not_own(fmus, host, tmp_path):
    """valgrind's memcheck over the C host's coupled run (both units: instantiation, the set-up,
    initialisation sweeps, steps, an FMU-state round trip through its bytes, free): no block
    lost, no invalid read or write. (Under a Python host RSS also moves with the allocator's
    arenas, which says nothing of the FMUs.)"""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is needed (apt-get install valgrind; make test installs it as root)")
    from gantry_cosim.fmi_host import run_host
    scenario = load_scenario(CRANE, stop=0.05)
    log = tmp_path / "memcheck.txt"
    run_host(host, scenario, ["payload.theta"], tmp_path, round_trip=True,
             wrapper=["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
                      "--error-exitcode=9", f"--log-file={log}"])
    text = log.read_text()
    assert "ERROR SUMMARY: 0 errors" in text and "definitely lost: 0 bytes" in text or \
        "All heap blocks were freed" in text, text[-3000:]


@pytest.mark.parametrize("name, version", [("TrolleyPayload", 2), ("FlexibleFrame", 3)])
def test_a_copy_without_binaries_compiles_from_its_sources_and_gives_the_same_results(fmus, fmus3, name, version,
                                                                                      tmp_path):
    """What a user on another platform does: `fmpy compile` (CMake over the FMU's SourceFiles,
    FMI 3.0: sources/buildDescription.xml) on a copy that lost its binaries."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is needed by fmpy's build (apt-get install cmake; make test installs it as root)")
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary
    path = (fmus if version == 2 else fmus3)[name]
    folder = tmp_path / "unzipped"
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder)
    shutil.rmtree(folder / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "build")
    assert list((folder / "binaries").glob(f"*/{name}.so"))
    start = STANDALONE.get(name, {})
    rebuilt = simulate_fmu(str(folder), output_interval=0.005, start_values=start)
    shipped = simulate_fmu(str(path), output_interval=0.005, start_values=start)
    _check(rebuilt, shipped, frame=name == "FlexibleFrame")


def test_the_results_do_not_depend_on_the_hosts_thread_count(fmus, tmp_path):
    """No threads inside and a fixed order of every sum: the frame standalone gives the same
    numbers, bit for bit, whatever the host's BLAS and OpenMP thread settings."""
    script = tmp_path / "run.py"
    script.write_text("import sys\nfrom fmpy import simulate_fmu\n"
                      f"r = simulate_fmu({str(fmus['FlexibleFrame'])!r}, stop_time=2.0, output_interval=0.005, "
                      f"start_values={STANDALONE['FlexibleFrame']!r})\n"
                      "print(repr(float(r['s_v'][-1])), repr(float(r['energy'][-1])), repr(float(r['R1_y'][-1])))\n")
    outputs = set()
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        done = subprocess.run([os.sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120)
        assert done.returncode == 0, done.stderr
        outputs.add(done.stdout)
    assert len(outputs) == 1, outputs


def test_an_fmi2_and_an_fmi3_unit_run_one_after_the_other_in_one_plain_process(fmus, fmus3, tmp_path):
    """No module table to share: the second FMU is not given the first one's code."""
    script = tmp_path / "both.py"
    script.write_text("import sys\nfrom fmpy import simulate_fmu\n"
                      f"a = simulate_fmu({str(fmus['TrolleyPayload'])!r}, stop_time=2.0, output_interval=0.005)\n"
                      f"b = simulate_fmu({str(fmus3['TrolleyPayload'])!r}, stop_time=2.0, output_interval=0.005)\n"
                      "print(len(a), len(b), float(abs(a['theta'] - b['theta']).max()))\n")
    done = subprocess.run([os.sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows_a, rows_b, difference = done.stdout.split()
    assert rows_a == rows_b == "401" and float(difference) == 0.0


def test_instances_in_two_threads_step_at_once_and_independently(fmus):
    """No global state: two instances stepped concurrently (ctypes releases the GIL in each
    call) give what each gives alone, bit for bit."""
    import threading
    from fmu_driver import instance, reals, step
    results = {}

    def run(key, distance):
        slave = instance(fmus["TrolleyPayload"], name=key, parameters={"profile": 1, "bb_distance": distance})
        for k in range(2000):
            step(slave, k * 0.005, 0.005)
        results[key] = reals(slave, ["x_T", "theta", "energy"])
        slave.close()
    threads = [threading.Thread(target=run, args=(f"t{d}", d)) for d in (3.0, 12.0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    run("alone", 3.0)
    assert results["t3.0"] == results["alone"] != results["t12.0"]


def test_fmi3_misuse_returns_fmi3_error_with_a_message(fmus3):
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave
    path = fmus3["TrolleyPayload"]
    model = read_model_description(path)
    refs = {v.name: v.valueReference for v in model.modelVariables}
    messages = []
    slave = FMU3Slave(guid=model.guid, unzipDirectory=unpacked(path), modelIdentifier="TrolleyPayload",
                      instanceName="misuse")
    slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: messages.append(
        (status, message.decode())))

    def status(call, *args):
        messages.clear()
        try:
            getattr(slave, call)(*args)
            return 0
        except FMICallException as error:
            return error.status
    assert status("doStep", 0.0, 0.005) == 3 and "before initialisation" in messages[-1][1]
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert status("getFloat64", [refs["profile"]]) == 3 and "is Integer, not Float64" in messages[-1][1]
    assert status("setFloat64", [refs["m_p"]], [10.0]) == 3 and "is fixed" in messages[-1][1]
    assert status("setFloat64", [refs["time"]], [1.0]) == 3 and "independent variable" in messages[-1][1]
    assert status("doStep", 0.0, 0.0) == 3 and "h must be > 0" in messages[-1][1]
    assert status("doStep", 0.0, 0.005) == 0
    assert slave.getFloat64([refs["time"]]) == [0.005]
    state = slave.getFMUState()                     # a freed state is refused, never read
    stale = ctypes.c_void_p(state.value)            # fmpy empties the pointer it frees
    slave.freeFMUState(state)
    assert status("setFMUState", stale) == 3 and "not made by this instance, or it was freed" in messages[-1][1]
    assert status("freeFMUState", stale) == 3 and "freed already" in messages[-1][1]
    kept = slave.getFMUState()
    assert status("setFMUState", kept) == 0
    slave.terminate()
    slave.freeInstance()                            # frees the state still held (valgrind: no leak)


def test_the_frame_takes_input_derivatives_for_the_step_end_and_the_payload_refuses_them(fmus):
    """fmi2SetRealInputDerivatives (canInterpolateInputs = true for the frame): a load with its
    first and second derivatives gives, bit for bit, the step that the load's value at t + h
    gives; they hold for one step only. The trolley unit, which holds its inputs, refuses them
    with fmi2Error."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    def opened(name, label):
        model = read_model_description(fmus[name])
        fmu = FMU2Slave(guid=model.guid, unzipDirectory=unpacked(fmus[name]),
                        modelIdentifier=model.coSimulation.modelIdentifier, instanceName=label)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        return fmu, {v.name: v.valueReference for v in model.modelVariables}
    (a, refs), (b, _) = opened("FlexibleFrame", "derivatives"), opened("FlexibleFrame", "values")
    load, rate, curvature, h = -1.2e4, 3.0e4, -2.0e5, 0.005
    a.setReal([refs["load_y"]], [load])
    a.setRealInputDerivatives([refs["load_y"], refs["load_y"]], [1, 2], [rate, curvature])
    b.setReal([refs["load_y"]], [load + h * rate + 0.5 * h * h * curvature])
    outputs = [refs[n] for n in ("s_v", "sd_v", "a0_v", "cp_v", "energy")]
    for fmu in (a, b):
        fmu.doStep(0.0, h)
    assert a.getReal(outputs) == b.getReal(outputs) and a.getReal(outputs)[0] != 0.0
    b.setReal([refs["load_y"]], [load])
    for fmu in (a, b):
        fmu.doStep(h, h)                              # a's derivatives were for one step
    assert a.getReal(outputs) == b.getReal(outputs)
    payload, prefs = opened("TrolleyPayload", "refuses")
    with pytest.raises(FMICallException) as refused:
        payload.setRealInputDerivatives([prefs["f_x"]], [1], [10.0])
    assert refused.value.status == 3
    for fmu in (a, b, payload):
        fmu.terminate()
        fmu.freeInstance()
