"""The built FMUs through fmpy: validation, units, state rollback and serialization, bad input."""
import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from cosim_master import SlaveError
from fmu_driver import instance, reals, step

pytestmark = pytest.mark.fmu
CRANE = ("FlexibleFrame", "TrolleyPayload")
ALL = CRANE + ("MassSpringDamper", "Pendulum", "AntiSwayController")


@pytest.mark.parametrize("name", ALL)
def test_fmu_passes_fmpy_validation(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


def fmutool_check(path, version="2.0"):
    """fmu-manipulation-toolbox's check of the FMU at ``path``: compliant, no semantic error."""
    fmutool = Path(sys.executable).with_name("fmutool")
    out = subprocess.run([str(fmutool), "-input", str(path), "-check"], capture_output=True, text=True)
    text = out.stdout + out.stderr
    assert f"compliant with FMI-{version}" in text and "No semantic error" in text, text
    assert "ERROR" not in text, text


@pytest.mark.parametrize("name", ALL)
def test_fmu_passes_fmu_manipulation_toolbox_check(fmus, name):
    fmutool_check(fmus[name])


@pytest.mark.parametrize("name", ALL)
def test_every_real_has_a_unit_and_outputs_declare_dependencies(fmus, name):
    root = ET.fromstring(zipfile.ZipFile(fmus[name]).read("modelDescription.xml"))
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    reals_ = [v for v in root.find("ModelVariables") if v.find("Real") is not None]
    assert reals_ and all(v.find("Real").get("unit") in units for v in reals_)
    outputs = root.find("ModelStructure").find("Outputs")
    assert all(u.get("dependencies") is not None for u in outputs)


def declared_dependencies(path, section):
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    names = [v.get("name") for v in root.find("ModelVariables")]
    return {names[int(u.get("index")) - 1]: {names[int(i) - 1] for i in (u.get("dependencies") or "").split()}
            for u in root.find("ModelStructure").find(section)}


# start values at which every dependency is active (trolley moving, drive from the input)
ACTIVE = {"FlexibleFrame": ({}, {"x_T": 5.3, "xd_T": 0.4, "xdd_T": 0.3, "load_x": 200.0, "load_y": -1.2e4,
                                 "load_z": 300.0, "K_yy": 2.5e5, "s_ref_v": -1e-3}),
          "TrolleyPayload": ({"profile": 0}, {"f_x": 500.0, "s_v": -2e-3, "sd_v": 1e-3, "a0_u": 0.1, "a0_v": 0.2,
                                              "a0_w": 0.1, "slope_u": 1e-4, "slope_v": 1e-3, "slope_w": 1e-4}),
          "MassSpringDamper": ({"k_c": 100.0, "d_c": 10.0}, {"F_ext": 5.0, "x_c": 0.1, "v_c": 0.2}),
          "Pendulum": ({}, {"a_pivot": 0.5}),
          "AntiSwayController": ({"t_start": 0.0}, {"x_T": 1.3, "xd_T": 0.2, "theta": 0.01, "theta_d": 0.05})}


# (output, input) pairs the frame's model structure declares but the physics zeroes by symmetry:
# a lateral load bends the girder only laterally (the sections' principal axes are the global
# ones), an axial load moves nothing laterally, and the feet's forces from the riding trolley's
# speed and acceleration cancel in some components at this state
STRUCTURAL_ZEROS = {"FlexibleFrame": {(o, "load_z") for o in ("s_v", "cp_v", "M_cp", "M_trolley")}
                    | {(f"girder_v_{k}", "load_z") for k in range(1, 6)}
                    | {("sd_w", "load_x")}
                    | {(f"R{k}_{c}", i) for k in range(1, 5) for c in "yz" for i in ("xd_T", "xdd_T")}}


def observed_dependencies(slave, inputs, outputs):
    """Which outputs change when each input is set, in the slave's current mode."""
    found = {name: set() for name in outputs}
    before = reals(slave, outputs)
    for name in inputs:
        value = reals(slave, [name])[0]
        slave.set_real(slave.refs([name]), [value * 1.01 + 0.01], 0.0)
        after = reals(slave, outputs)
        for out, b, a in zip(outputs, before, after):
            if a != b:
                found[out].add(name)
        before = after
    return found


@pytest.mark.parametrize("name", ALL)
def test_model_structure_declares_what_the_fmu_does(fmus, name):
    """After initialisation no output moves when an input is set (outputs change only in
    doStep): every Outputs entry lists no dependency. In initialisation mode the outputs
    follow the inputs: InitialUnknowns lists every input an output follows; what it lists and
    the outputs do not follow are the frame's zeros of symmetry (STRUCTURAL_ZEROS), which
    round-off shows or hides."""
    parameters, inputs = ACTIVE[name]
    step_mode = declared_dependencies(fmus[name], "Outputs")
    initial = declared_dependencies(fmus[name], "InitialUnknowns")
    outputs = sorted(step_mode)
    slave = instance(fmus[name], parameters=parameters, inputs=inputs, initialize=False)
    try:
        input_names = [v.name for v in slave.interface.of("input")]
        observed = observed_dependencies(slave, input_names, outputs)
        assert all(observed[o] <= initial[o] for o in outputs), {o: observed[o] - initial[o] for o in outputs}
        unobserved = {(o, i) for o in outputs for i in initial[o] - observed[o]}
        assert unobserved <= STRUCTURAL_ZEROS.get(name, set()), unobserved - STRUCTURAL_ZEROS.get(name, set())
        slave.exit_initialization(0.0)
        step(slave, 0.0, 0.005)
        observed = observed_dependencies(slave, input_names, outputs)
        assert all(not deps for deps in observed.values()) and all(not deps for deps in step_mode.values())
    finally:
        slave.close()


def drive(slave, steps, h=0.005, t0=0.0, inputs=None):
    for k in range(steps):
        step(slave, t0 + k * h, h, inputs)


@pytest.mark.parametrize("name, inputs, watch", [
    ("TrolleyPayload", None, ["x_T", "theta", "phi", "delta", "energy"]),
    ("FlexibleFrame", {"x_T": 6.0, "load_y": -1.2e4}, ["s_v", "sd_v", "a0_v", "cp_v", "energy"]),
])
def test_rollback_reproduces_the_run_bit_for_bit(fmus, name, inputs, watch):
    slave = instance(fmus[name], parameters={"profile": 2} if name == "TrolleyPayload" else None)
    slave_inputs = dict(inputs or {})
    if name == "FlexibleFrame":
        slave.set_real(slave.refs(["load_y"]), [-1.5e4])           # a step load: the frame vibrates
    drive(slave, 50, inputs=slave_inputs)
    state = slave.get_state()
    drive(slave, 100, t0=0.25, inputs=slave_inputs)
    first = reals(slave, watch)
    slave.set_state(state)
    drive(slave, 100, t0=0.25, inputs=slave_inputs)
    assert reals(slave, watch) == first
    data = slave.serialize_state(state)
    slave.free_state(state)
    fresh = instance(fmus[name], name="fresh")
    restored = fresh.deserialize_state(data)
    fresh.set_state(restored)
    drive(fresh, 100, t0=0.25, inputs=slave_inputs)
    assert reals(fresh, watch) == first
    for s in (slave, fresh):
        s.close()


def test_payload_standalone_bang_bang_on_a_rigid_girder(fmus):
    slave = instance(fmus["TrolleyPayload"], parameters={"profile": 1, "bb_distance": 6.0})
    drive(slave, 4000)
    x, theta = reals(slave, ["x_T", "theta"])
    assert 5.5 < x < 6.5 and abs(theta) < 0.2
    slave.close()


def test_frame_standalone_holds_its_static_deflection(fmus):
    slave = instance(fmus["FlexibleFrame"], inputs={"x_T": 6.0, "load_y": -1.2e4})
    v0 = reals(slave, ["cp_v"])[0]
    drive(slave, 400)
    assert v0 < 0 and reals(slave, ["cp_v"])[0] == pytest.approx(v0, rel=1e-9)
    slave.close()


@pytest.mark.parametrize("name, parameters, message", [
    ("TrolleyPayload", {"m_p": -5.0}, "m_p = -5.0 must be > 0"),
    ("TrolleyPayload", {"profile": 7}, "profile = 7"),
    ("TrolleyPayload", {"k": math.inf}, "k = inf is not finite"),
    ("FlexibleFrame", {"E": 0.0}, "girder.E = 0.0 must be > 0"),
    ("FlexibleFrame", {"L_b": -1.0}, "span = -1.0 must be > 0"),
    ("FlexibleFrame", {"n_girder": 0}, "n_girder = 0"),
    ("FlexibleFrame", {"leg_Iz": 0.0}, "leg.Iz = 0.0"),
    ("FlexibleFrame", {"rho_inf_high": 1.5}, "rho_inf_high = 1.5 must be in [0, 1]"),
    ("FlexibleFrame", {"f_high": -1.0}, "f_high = -1.0 must be ≥ 0"),
])
def test_bad_parameters_fail_initialisation_naming_the_value(fmus, name, parameters, message):
    """Logged as an error when initialisation ends (the master raises on it), and every step
    is then refused with the same message; never fmi2Fatal, which pythonfmu logs with a NULL
    category that aborts OMSimulator."""
    slave = instance(fmus[name], parameters=parameters, initialize=False)
    with pytest.raises(SlaveError) as caught:
        slave.exit_initialization(0.0)
    assert message in str(caught.value) and not caught.value.fatal
    with pytest.raises(SlaveError) as caught:
        slave.do_step(0.0, 0.005)
    assert "initialisation failed" in str(caught.value) and message in str(caught.value)
    slave.close()


@pytest.mark.parametrize("name, inputs, message", [
    ("FlexibleFrame", {"load_y": math.nan}, "input load_y = nan"),
    ("FlexibleFrame", {"x_T": 12.5}, "x_T = 12.5 m"),
    ("TrolleyPayload", {"a0_v": math.inf}, "input a0_v = inf"),
    ("TrolleyPayload", lambda t: {"s_v": -15.0 * t * t, "sd_v": -30.0 * t, "a0_v": -30.0},   # the girder falls
     "half the rope"),                                        # away faster than g: free flight, then refused
])
def test_bad_inputs_discard_the_step_naming_the_value(fmus, name, inputs, message):
    """The refused step names the value, is not fatal, and leaves every output as it was
    before that step (fmi2Discard: the state stays at the step's start)."""
    slave = instance(fmus[name], inputs={"x_T": 6.0} if name == "FlexibleFrame" else None)
    drive(slave, 2)
    outputs = [v.variable.name for v in slave.interface.model.outputs]
    with pytest.raises(SlaveError) as caught:
        for k in range(200):
            before = reals(slave, outputs)
            t = 0.01 + k * 0.005
            step(slave, t, 0.005, inputs(t) if callable(inputs) else inputs)
    assert message in str(caught.value) and not caught.value.fatal
    assert reals(slave, outputs) == before
    slave.close()


def test_parameter_change_after_initialisation_is_refused(fmus):
    slave = instance(fmus["TrolleyPayload"])
    with pytest.raises(SlaveError, match="parameter m_p is fixed"):
        slave.set_start_values({"m_p": 100.0})
    assert slave.get_values(["m_p"]) == {"m_p": 1200.0}         # ignored, and the instance goes on
    step(slave, 0.0, 0.005)
    slave.close()


def test_a_host_without_scipy_is_told_what_is_missing_and_fails(python_fmus, tmp_path):
    """A host Python that lacks scipy, with the pythonfmu build: instantiation succeeds, the
    missing module and the fix are logged when initialisation ends and printed to standard
    error, and exitInitializationMode is fmi2Fatal (pythonfmu's only status above Discard), so
    fmpy's simulate fails instead of returning the start as a result. (The native build needs
    no Python: tests/test_native.py.)"""
    script = tmp_path / "host.py"
    script.write_text(
        "import sys\n"
        "sys.modules['scipy'] = None\n"                 # this host Python has no scipy
        f"sys.path[:0] = [{str(Path(__file__).parent)!r}]\n"
        "from fmu_driver import instance\n"
        "from cosim_master import SlaveError\n"
        f"slave = instance({str(python_fmus['FlexibleFrame'])!r}, initialize=False)\n"
        "try:\n"
        "    slave.exit_initialization(0.0)\n"
        "except SlaveError as error:\n"
        "    print('LOGGED:', error, 'FATAL:', error.fatal)\n"
        "import fmpy\n"
        f"fmpy.simulate_fmu({str(python_fmus['FlexibleFrame'])!r}, stop_time=0.1)\n"
        "print('SIMULATED')\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "TMPDIR": str(tmp_path)})     # what it unpacks stays in tmp_path
    assert out.returncode != 0 and "SIMULATED" not in out.stdout, out.stdout
    assert "FATAL: True" in out.stdout and "fmi2ExitInitializationMode failed" in out.stderr
    for text in (out.stdout, out.stderr):
        assert "scipy" in text and "pip install numpy scipy" in text and "gantry-cosim host-env" in text


def test_two_instances_in_one_process_are_independent(fmus):
    a = instance(fmus["TrolleyPayload"], name="a", parameters={"profile": 1, "bb_distance": 3.0})
    b = instance(fmus["TrolleyPayload"], name="b", parameters={"profile": 1, "bb_distance": 12.0})
    drive(a, 1000)
    drive(b, 1000)
    alone = instance(fmus["TrolleyPayload"], name="c", parameters={"profile": 1, "bb_distance": 3.0})
    drive(alone, 1000)
    assert reals(a, ["x_T"]) == reals(alone, ["x_T"]) != reals(b, ["x_T"])
    for s in (a, b, alone):
        s.close()


def test_frame_fmu_reports_support_forces_and_bending_moments(fmus):
    """Static: the feet carry the cable pull plus the trolley's weight; sagging under the trolley."""
    slave = instance(fmus["FlexibleFrame"], inputs={"x_T": 6.0, "load_y": -1.2e4})
    drive(slave, 10)
    names = [f"R{k}_y" for k in range(1, 5)] + ["M_cp", "M_trolley"]
    values = dict(zip(names, reals(slave, names)))
    assert sum(values[f"R{k}_y"] for k in range(1, 5)) == pytest.approx(1.2e4 + 50 * 9.81, rel=1e-9)
    assert values["M_cp"] > 0 and values["M_trolley"] == pytest.approx(values["M_cp"], rel=1e-9)
    slave.close()


def test_on_demand_outputs_follow_every_step(fmus):
    slave = instance(fmus["FlexibleFrame"], inputs={"x_T": 6.0, "load_y": -1.2e4})
    drive(slave, 5)
    first = reals(slave, ["M_cp"])[0]
    assert reals(slave, ["M_cp"])[0] == first                  # cached until the next step
    drive(slave, 1, t0=0.025, inputs={"load_y": -2.4e4})         # a new load: the girder starts to move
    drive(slave, 20, t0=0.03)
    assert reals(slave, ["M_cp"])[0] > first * 1.2
    slave.close()


MISUSE = {"doStep before initialisation": "before initialisation has ended",
          "doStep in initialisation": "before initialisation has ended",
          "getReal of a missing value reference": "does not exist",
          "setReal of a missing value reference": "does not exist",
          "setReal of an output": "is an output",
          "getReal of an Integer": "is Integer, not Real",
          "setReal of an Integer": "is Integer, not Real",
          "getInteger of a Real": "is Real, not Integer",
          "getBoolean of a Real": "is Real, not Boolean",
          "setReal of a fixed parameter": "is fixed",
          "doStep with h = 0": "h = 0.0: h must be > 0",
          "doStep with h = NaN": "h = nan: h must be > 0",
          "doStep with h < 0": "h = -0.01: h must be > 0",
          "doStep at a time the instance is not at": "t = 5.0 s, but this instance is at t = 0.0 s",
          "doStep after terminate": "after terminate"}


@pytest.mark.parametrize("build", ["native", "python"])
@pytest.mark.parametrize("name", ALL)
def test_misuse_at_the_fmi_boundary_is_logged_and_refused_never_fatal(fmus, python_fmus, name, build, tmp_path):
    """Each wrong call gets an error in the log naming the value, nothing reaches fmi2Fatal, and
    the instance answers the next call. The native FMUs return fmi2Error, as the standard asks;
    the pythonfmu builds can only discard a wrong doStep and return OK for the other calls, so
    they also refuse the next doStep (fmi2Discard) naming the refused call."""
    path = (fmus if build == "native" else python_fmus)[name]
    out = subprocess.run([sys.executable, str(Path(__file__).parent / "fmi_misuse.py"), str(path)],
                         capture_output=True, text=True, timeout=120,
                         env={**os.environ, "TMPDIR": str(tmp_path)})     # its extracted FMUs stay in tmp_path
    assert out.returncode == 0, out.stderr[-2000:]
    tries = {r["try"]: r for r in map(json.loads, out.stdout.splitlines())}
    for label, said in MISUSE.items():
        if label not in tries:                   # get/setReal of an Integer: only FMUs with an Integer
            assert label.endswith("Real of an Integer")
            continue
        r = tries[label]
        assert r["answers"] and r["status"] < 4, r
        assert r["status"] == (3 if build == "native" else 2 if label.startswith("doStep") else 0), r
        assert r["log_status"] == 3 and any(said in m for m in r["messages"]), r
    if build == "python":        # the calls that returned OK refused the next doStep, naming the first of them
        first_step = tries["doStep with h = 0"]
        assert first_step["status"] == 2 and any("an earlier call was refused" in m and "value reference" in m
                                                 for m in first_step["messages"]), first_step
    valid = tries["a valid doStep"]
    assert valid["status"] == 0 and valid["messages"] == []
    both = tries["two non-finite parameters"]
    assert all(f"{n} = nan is not finite" in " ".join(both["messages"]) for n in both["names"])
    assert both["status"] == (3 if build == "native" else 0)


@pytest.mark.parametrize("name", ALL)
def test_the_readme_tables_are_the_fmus_own_definitions(fmus, name):
    """Each FMU's README carries its variables as generated from the built FMU, so they cannot
    drift (regenerate with gantry-cosim describe --update-readmes)."""
    from cosim_master.interop.describe import END, MARK, tables
    from gantry_cosim.fmu_builder import FMUS, SOURCE
    readme = ((SOURCE / FMUS[name][0]).parent / "README.md").read_text(encoding="utf-8")
    block = readme.split(MARK.format(name=name), 1)[1].split(END.format(name=name), 1)[0]
    assert block.strip() == tables(fmus[name]).strip()
