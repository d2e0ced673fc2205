"""The FMI 3.0 builds: the checkers, standalone runs, the paper's 12 m case under this master
against the FMI 2.0 units, a mixed system (with rollback), fmi3Error for bad inputs, the
trolley-point terminals, and the exported SSP in other hosts."""
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
import pytest

from cosim_master import load_scenario, run_scenario
from cosim_master.interop.export import write_ssp
from conftest import REPOSITORY
from test_fmus import fmutool_check
from test_interop import _has_tbb, _in_omsimulator, check_agreement

SCENARIOS = REPOSITORY / "scenarios"
VARIABLES = ["payload.theta", "payload.phi", "payload.x_T", "frame.cp_v"]
UNITS = ["FlexibleFrame", "TrolleyPayload", "MassSpringDamper", "Pendulum"]


@pytest.mark.parametrize("name", UNITS)
def test_fmi3_units_pass_fmpy_and_the_fmu_manipulation_toolbox(fmus3, name):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmus3[name])) == []
    fmutool_check(fmus3[name], "3.0")


@pytest.mark.parametrize("name", UNITS)
def test_fmi3_units_run_standalone_as_their_fmi2_builds_do(fmus, fmus3, name):
    """fmpy simulate_fmu with each FMU's defaults: the same physics and adapters, so the same
    numbers to the last bit."""
    two = fmpy.simulate_fmu(str(fmus[name]), stop_time=1.0, output_interval=0.005)
    three = fmpy.simulate_fmu(str(fmus3[name]), stop_time=1.0, output_interval=0.005)
    assert len(two) == len(three) == 201
    for column in two.dtype.names:
        assert np.array_equal(two[column], three[column]), column


def _compare(a, b):
    return max(float(np.max(np.abs(a[n] - b[n])) / max(np.max(np.abs(b[n])), 1e-300)) for n in b.dtype.names)


def test_the_12m_case_on_fmi3_units_equals_the_fmi2_run(fmus, fmus3):
    """The shipped FMI 3.0 scenario against the paper's FMI 2.0 one (the first 4 s, both runs):
    equal to 1e-12 relative, measured 0 (bit for bit) over the whole 20 s."""
    two = run_scenario(load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", stop=4.0))
    three = run_scenario(load_scenario(SCENARIOS / "fmi3" / "bang-bang-12m.toml", stop=4.0))
    for run in ("base", "rigid"):
        assert three[run].completed and two[run].completed
        assert _compare(three[run].data, two[run].data) <= 1e-12


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "iterative"])
def test_a_mixed_system_runs_like_the_fmi2_one_with_rollback(fmus, fmus3, algorithm):
    """FMI 3.0 frame with the FMI 2.0 trolley unit; the iterated coupling rolls both back with
    get/set FMU state every step."""
    two = run_scenario(load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", algorithm=algorithm, stop=1.0),
                       runs=["base"])["base"]
    mixed = run_scenario(load_scenario(SCENARIOS / "fmi3" / "mixed.toml", algorithm=algorithm, stop=1.0),
                         runs=["base"])["base"]
    assert mixed.completed, mixed.error
    assert _compare(mixed.data, two.data) <= 1e-12


def test_bad_inputs_give_fmi3_error_and_a_message_naming_the_value(fmus3):
    """FMI 2.0 can only discard such a step; FMI 3.0 returns fmi3Error, and the master's error
    names the input. A step the physics refuses (the payload flying at the trolley) stays fmi3Discard."""
    from cosim_master.errors import SlaveError
    from cosim_master.fmi.opening import open_slave
    slave = open_slave(fmus3["FlexibleFrame"], "frame3")
    try:
        slave.setup(0.0)
        slave.enter_initialization(0.0)
        slave.exit_initialization(0.0)
        slave.set_real(slave.refs(["load_y"]), [float("nan")])
        with pytest.raises(SlaveError, match="load_y = nan") as caught:
            slave.do_step(0.0, 0.005)
        assert "status error" in str(caught.value).lower() or "load_y" in str(caught.value)
    finally:
        slave.close()


def test_fmi3_status_codes_for_bad_input_and_refused_step(fmus3):
    """The raw statuses: 3 (fmi3Error) for a non-finite input, 2 (fmi3Discard) for a payload in
    free flight within half its rope of the trolley, and the instance steps on afterwards."""
    from ctypes import byref, c_bool, c_double
    from cosim_master.fmi.opening import open_slave
    slave = open_slave(fmus3["TrolleyPayload"], "payload3")
    flags = (c_bool(), c_bool(), c_bool(), c_double())

    def step(t):
        return slave._raw[2](slave._component, t, 0.005, True, *(byref(f) for f in flags))
    try:
        slave.setup(0.0)
        slave.enter_initialization(0.0)
        slave.exit_initialization(0.0)
        refs = slave.refs(["a0_v", "sd_v"])
        slave.set_real(refs, [float("inf"), 0.0])
        assert step(0.0) == 3
        slave.set_real(refs, [0.0, -20.0])               # the girder point drops away: free flight
        statuses = [step(0.005 * k) for k in range(100)]
        refused = statuses.index(2)                      # refused, not an error: the state stays
        assert refused > 0 and set(statuses[:refused]) == {0}
        slave.set_real(refs, [0.0, 0.0])
        assert step(0.005 * refused) == 0
        assert any("a0_v = inf" in m for _, m in slave.messages)
        assert any("half the rope" in m for _, m in slave.messages)
    finally:
        slave.close()


def test_the_trolley_point_is_a_terminal_of_both_units(fmus3):
    """terminalsAndIcons.xml: the same terminals and members in the frame and the trolley
    unit, each member a variable of the FMU, outputs on one side and inputs on the other."""
    def terminals(name):
        with zipfile.ZipFile(fmus3[name]) as archive:
            root = ElementTree.fromstring(archive.read("terminalsAndIcons/terminalsAndIcons.xml"))
        return {t.get("name"): [m.get("variableName") for m in t] for t in root.iter("Terminal")}
    frame, payload = terminals("FlexibleFrame"), terminals("TrolleyPayload")
    assert set(frame) == set(payload) == {"girderPoint", "trolleyLoad"} and frame == payload
    causality = {name: {v.name: v.causality for v in fmpy.read_model_description(str(fmus3[name])).modelVariables}
                 for name in ("FlexibleFrame", "TrolleyPayload")}
    for member in frame["girderPoint"]:
        assert causality["FlexibleFrame"][member] == "output" and causality["TrolleyPayload"][member] == "input"
    for member in frame["trolleyLoad"]:
        assert causality["TrolleyPayload"][member] == "output" and causality["FlexibleFrame"][member] == "input"


@pytest.fixture(scope="module")
def exported_mixed(fmus, fmus3, tmp_path_factory):
    folder = tmp_path_factory.mktemp("mixed")
    scenario = load_scenario(SCENARIOS / "fmi3" / "mixed.toml", algorithm="jacobi")
    master = run_scenario(scenario, runs=["base"])["base"]
    assert master.completed, master.error
    return {"ssp": write_ssp(scenario, folder / "mixed.ssp"), "master": master.data,
            "steps": scenario.simulation.steps, "step": scenario.simulation.step}


def test_export_writes_a_mixed_ssp_that_names_both_versions(exported_mixed):
    with zipfile.ZipFile(exported_mixed["ssp"]) as archive:
        names = set(archive.namelist())
        versions = {}
        for name in names:
            if name.endswith(".fmu"):
                with zipfile.ZipFile(archive.open(name)) as fmu:
                    versions[Path(name).name] = ElementTree.fromstring(fmu.read("modelDescription.xml")).get("fmiVersion")
    assert sorted(versions.values()) == ["2.0", "3.0"]


def test_ecos_runs_the_mixed_ssp_as_this_master_does(exported_mixed):
    if not _has_tbb():
        pytest.skip("ecos needs Debian's libtbb12")
    pytest.importorskip("ecospy")
    from cosim_master.interop.engines import run_ecos
    check_agreement(run_ecos(exported_mixed["ssp"], VARIABLES, exported_mixed["steps"], exported_mixed["step"]),
                    exported_mixed)


def test_omsimulator_runs_the_mixed_ssp_as_this_master_does(exported_mixed):
    _in_omsimulator(exported_mixed, VARIABLES)


def test_the_frame_fmu_ships_its_mesh_with_frequencies_and_mode_shapes(fmus, fmus3):
    """resources/mesh.json (both versions): each shipped mode satisfies K φ = ω² M φ of the
    mesh assembled here (relative residual measured 1.2e-8, the dense eigensolver's round-off on
    a stiffness matrix spanning twelve decades; a wrong shape or frequency gives order 1), and
    is M-orthonormal."""
    import json

    from crane_frame import GantryGeometry, assemble
    matrices = assemble(GantryGeometry().mesh())
    for path in (fmus["FlexibleFrame"], fmus3["FlexibleFrame"]):
        data = json.loads(zipfile.ZipFile(path).read("resources/mesh.json"))
        assert len(data["nodes"]) == 57 and len(data["mode_shapes"]["shapes"]) == 10
        for f, shape in zip(data["frequencies_hz"], data["mode_shapes"]["shapes"]):
            q = np.asarray(shape).ravel()[matrices.free]
            stiffness, mass = matrices.K @ q, matrices.M @ q
            assert np.linalg.norm(stiffness - (2 * np.pi * f) ** 2 * mass) <= 1e-6 * np.linalg.norm(stiffness)
            assert q @ mass == pytest.approx(1.0, rel=1e-10)
