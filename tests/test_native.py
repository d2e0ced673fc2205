"""The native FMUs (C, no Python on the host): what they link, their results against the
pythonfmu builds of the same slaves (the readable reference, build/fmus/python/), and a plain C
host that runs them with no co-simulation engine installed."""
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
from cosim_master.scenario import FMU_DIR_VARIABLE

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
    """The quantity a column is a component of (payload.F_c_x → payload.F_c, frame.R3_y → frame.R)."""
    return re.sub(r"_[uvwxyz]$", "", re.sub(r"\d", "", column))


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
# displacement) are held to 5e-9: the axial components, the slope, the bending moment under the
# trolley and the support forces sum terms 1e3-1e4 times their value (EA u', K_cf q), and the
# reference differs from itself by 2.5e-10 in those columns when numpy's BLAS runs 1 thread
# instead of 2 (closed loop, 25 s); measured native against reference: 1.2e-9 there, 2.8e-9
# over 200 s parked (README, "Native FMUs").
TOLERANCE, FRAME = 1e-10, 5e-9
FRAME_COLUMNS = re.compile(r"frame\..*|payload\.(load_x|s_ref_[vw])")


def _check(native, reference, frame=False):
    """The deviations, each within its bound (``frame``: every column is the frame's)."""
    found = deviations(native, reference)
    bound = {c: FRAME if frame or FRAME_COLUMNS.fullmatch(c) else TOLERANCE for c in found}
    assert all(found[c] <= bound[c] for c in found), {c: v for c, v in found.items() if v > bound[c]}
    return found


CASES = {
    "12 m bang-bang": (CRANE, {}),
    "12 m bang-bang, reduced frame": (CRANE, {"settings": {"frame.n_modes": 20}}),
    "200 s parked, zeta = 0": (CRANE, {"stop": 200.0, "settings": {"payload.profile": 0, "payload.x_T0": 6.0}}),
    "closed loop": (CONTROL, {}),
}


@pytest.mark.parametrize("case", CASES)
def test_the_native_units_give_the_pythonfmu_units_results(monkeypatch, fmus, case):
    path, overrides = CASES[case]
    native, reference = _pair(monkeypatch, path, **overrides)
    found = _check(native, reference)
    assert len(found) > 40              # every output of every unit was compared


# standalone start values that set each unit moving (the frame's default rests in equilibrium,
# where its rates are round-off around zero)
STANDALONE = {"FlexibleFrame": {"undeformed_start": True, "zeta": 0.01, "load_y": -1.2e4}}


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
        _check(native, expected, frame=name == "FlexibleFrame")


def _references(fmu: Path) -> tuple:
    root = ElementTree.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    refs = {v.get("name"): (int(v.get("valueReference")), next(iter(v)).tag[0].lower())
            for v in root.find("ModelVariables")}
    return root.get("guid"), refs


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """tests/fmi_host.c compiled with the FMI headers the FMUs ship."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    folder = tmp_path_factory.mktemp("host")
    headers = REPOSITORY / "fmus" / "common" / "native"
    program = folder / "fmi_host"
    subprocess.run(["cc", "-O2", "-std=c99", f"-I{headers}", "-o", str(program),
                    str(REPOSITORY / "tests" / "fmi_host.c"), "-ldl"], check=True)
    return program


def test_a_plain_c_host_runs_the_coupled_12m_case_as_this_master_does(fmus, host, tmp_path):
    """dlopen, the FMI 2.0 functions and nothing else: the scenario's connections, parameters
    and Gauss–Seidel order (payload first), against this master's run of the same case."""
    scenario = load_scenario(CRANE)
    master = run_scenario(scenario, runs=["base"])["base"]
    assert master.completed, master.error
    units = {"frame": 0, "payload": 1}
    guids, refs, libraries = {}, {}, {}
    for name, index in units.items():
        guids[name], refs[name] = _references(scenario.fmus[name].path)
        libraries[name] = _binary(scenario.fmus[name].path, tmp_path / name)
    arguments = []
    for name, values in scenario.parameters_for("base").items():
        for variable, value in values.items():
            vr, kind = refs[name][variable]
            arguments.append(f"set:{units[name]}:{kind}:{vr}:{float(value)!r}")
    for c in scenario.connections:
        arguments.append(f"link:{units[c.source[0]]}:{refs[c.source[0]][c.source[1]][0]}:"
                         f"{units[c.target[0]]}:{refs[c.target[0]][c.target[1]][0]}")
    wanted = ["payload.theta", "payload.phi", "payload.x_T", "frame.cp_v", "payload.buffer_work"]
    for column in wanted:
        name, variable = column.split(".")
        arguments.append(f"out:{units[name]}:{refs[name][variable][0]}")
    sim = scenario.simulation
    done = subprocess.run([str(host), str(libraries["frame"]), guids["frame"], str(libraries["payload"]),
                           guids["payload"], repr(sim.stop), repr(sim.step), *arguments],
                          capture_output=True, text=True, timeout=120, env={})
    assert done.returncode == 0, done.stderr
    lines = done.stdout.split("\n")
    assert lines[0] == f"steps {sim.steps}"
    values = [float(line.split()[1]) for line in lines[1:len(wanted) + 1]]
    for column, value in zip(wanted, values):
        final = master.data[column][-1]
        assert abs(value - final) <= 1e-12 * np.max(np.abs(master.data[column])), (column, value, final)
