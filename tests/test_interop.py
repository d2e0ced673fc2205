"""The FMUs outside this master: exported SSP/OSP files run in libcosim and ecos, and each FMU
runs standalone in fmpy with its default experiment."""
import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim_master import load_scenario, run_scenario
from cosim_master.interop.export import write_osp, write_ssp
from conftest import REPOSITORY

pytestmark = pytest.mark.fmu
CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"
VARIABLES = ["payload.theta", "payload.phi", "payload.x_T", "frame.cp_v"]


def _has_tbb():
    return ctypes.util.find_library("tbb") is not None or Path("/usr/lib/x86_64-linux-gnu/libtbb.so.12").exists()


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    scenario = load_scenario(CRANE, algorithm="jacobi")
    master = run_scenario(scenario, runs=["base"])["base"]
    assert master.completed, master.error
    return {"ssp": write_ssp(scenario, folder / "crane.ssp"), "osp": write_osp(scenario, folder / "osp"),
            "master": master.data, "steps": scenario.simulation.steps, "step": scenario.simulation.step}


CONTROL = REPOSITORY / "scenarios" / "control" / "feedback.toml"
CONTROL_VARIABLES = VARIABLES + ["controller.f_wanted"]


@pytest.fixture(scope="module")
def exported_control(fmus, tmp_path_factory):
    """The three-unit closed loop (controller, payload, frame), Jacobi, exported as SSP."""
    folder = tmp_path_factory.mktemp("export-control")
    scenario = load_scenario(CONTROL, algorithm="jacobi", stop=10.0)
    master = run_scenario(scenario, runs=["base"])["base"]
    assert master.completed, master.error
    return {"ssp": write_ssp(scenario, folder / "control.ssp"), "osp": write_osp(scenario, folder / "osp"),
            "master": master.data, "steps": scenario.simulation.steps, "step": scenario.simulation.step,
            "variables": CONTROL_VARIABLES}


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_the_closed_loop_runs_in_other_engines_as_under_this_master(exported_control, engine):
    if engine == "ecos" and not _has_tbb():
        pytest.skip("ecos needs Debian's libtbb12 (apt-get install -y libtbb12; make test installs it as root)")
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    from cosim_master.interop import engines
    runner = engines.run_libcosim if engine == "libcosim" else engines.run_ecos
    check_agreement(runner(exported_control["ssp"], CONTROL_VARIABLES, exported_control["steps"],
                           exported_control["step"]), exported_control)


def check_agreement(data, exported):
    from cosim_master.interop.engines import agreement
    assert len(data) == exported["steps"]
    worst = agreement(data, exported["master"], exported.get("variables", VARIABLES))
    # max |a − b| / max |b| over the run; measured 7.4e-12 (libcosim), 5.7e-14 (ecos)
    assert max(worst.values()) < 1e-9, worst


@pytest.mark.parametrize("kind", ["osp", "ssp"])
def test_libcosim_reproduces_the_master_jacobi_run(exported, kind):
    pytest.importorskip("libcosimpy")
    from cosim_master.interop.engines import run_libcosim
    check_agreement(run_libcosim(exported[kind], VARIABLES, exported["steps"], exported["step"]), exported)


def test_ecos_reproduces_the_master_jacobi_run(exported, tmp_path, monkeypatch):
    if not _has_tbb():
        pytest.skip("ecos needs Debian's libtbb12 (apt-get install -y libtbb12; make test installs it as root)")
    pytest.importorskip("ecospy")
    from cosim_master.interop.engines import run_ecos
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    check_agreement(run_ecos(exported["ssp"], VARIABLES, exported["steps"], exported["step"]), exported)
    assert not list(tmp_path.iterdir()), "ecos left its unpacked SSP in TMPDIR"


def _in_omsimulator(exported, variables):
    """Run the exported SSP in OMSimulator's command line with an empty environment (`env -i`:
    the native FMUs need no Python, no LD_PRELOAD, no PYTHONPATH; skipped without $OMSIMULATOR,
    its executable), check it against this master's run and that it logs no error; its log."""
    executable = os.environ.get("OMSIMULATOR")
    if not executable or not Path(executable).exists():
        pytest.skip("set OMSIMULATOR to OMSimulator's executable (.ci/run unpacks one when it has it)")
    from cosim_master.interop.engines import run_omsimulator
    stop = exported["steps"] * exported["step"]
    data, log = run_omsimulator(exported["ssp"], variables, stop, executable)
    check_agreement(data, exported)
    assert "error" not in log.lower().replace("0 errors", "")
    return log


def test_omsimulator_command_line_runs_the_ssp_as_exported(exported):
    """OMSimulator's command line, with an empty environment, runs the file at its own step (the org.openmodelica annotation) and reports no algebraic loop while
    stepping (ModelStructure declares none); skipped without $OMSIMULATOR (its executable)."""
    log = _in_omsimulator(exported, VARIABLES)
    loops = [line for line in log.splitlines() if "Alg. loop" in line]
    assert len(loops) <= 1, loops                # at most the coupled initialisation, never per step


def test_export_carries_parameters_units_and_initial_inputs(exported):
    import zipfile
    import xml.etree.ElementTree as ET
    ssd = ET.fromstring(zipfile.ZipFile(exported["ssp"]).read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    params = {(c.get("name"), p.get("name")): p for c in ssd.iter(f"{{{ns['ssd']}}}Component")
              for p in c.iter(f"{{{ns['ssv']}}}Parameter")}
    assert params[("payload", "bb_distance")].find("ssv:Real", ns).get("value") == "12.0"
    load = float(params[("frame", "load_y")].find("ssv:Real", ns).get("value"))
    assert -1.3e4 < load < -1.1e4                       # the coupled initial cable pull, not 0
    units = [c.find("ssc:Real", ns).get("unit") for c in ssd.iter(f"{{{ns['ssd']}}}Connector")]
    assert "m" in units and "N" in units
    defined = {u.get("name"): u.find("ssc:BaseUnit", ns).attrib for u in ssd.iter(f"{{{ns['ssc']}}}Unit")}
    assert set(units) <= set(defined) and defined["N"] == {"kg": "1", "m": "1", "s": "-2"}   # SSP 1.0 §5.3
    assert ssd.get("name").isidentifier() and ssd.find("ssd:System", ns).get("name").isidentifier()
    assert len(list(ssd.iter(f"{{{ns['ssd']}}}Connection"))) == 41
    assert (exported["osp"].parent / "TrolleyPayload.fmu").exists()


def test_export_command_writes_both(fmus, tmp_path):
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "export", str(CRANE), "--ssp",
                          str(tmp_path / "c.ssp"), "--osp", str(tmp_path / "osp")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "c.ssp").exists() and (tmp_path / "osp" / "OspSystemStructure.xml").exists()


def test_payload_fmu_runs_standalone_with_its_default_experiment(fmus):
    from fmpy import simulate_fmu
    r = simulate_fmu(str(fmus["TrolleyPayload"]))          # built-in bang-bang, girder inputs at 0
    assert r["time"][-1] == pytest.approx(20.0)
    assert 0.05 < np.abs(r["theta"]).max() < 0.2 and 10.0 < r["x_T"][-1] < 12.1


def test_frame_fmu_runs_standalone_and_holds_its_static_deflection(fmus):
    from fmpy import simulate_fmu
    r = simulate_fmu(str(fmus["FlexibleFrame"]), start_values={"load_y": -1.2e4})
    assert r["cp_v"][0] < -2e-3 and np.ptp(r["cp_v"]) < 1e-12
    damped = simulate_fmu(str(fmus["FlexibleFrame"]),
                          start_values={"load_y": -1.2e4, "undeformed_start": True, "zeta": 0.05})
    assert damped["cp_v"][-1] == pytest.approx(r["cp_v"][0], rel=1e-6)


def test_omsimulator_runs_the_closed_loop_as_exported(exported_control):
    """The three-unit SSP in OMSimulator's command line (measured 9.2e-12 relative at most)."""
    _in_omsimulator(exported_control, CONTROL_VARIABLES)


def test_omsimulator_fails_on_a_pythonfmu_build_whose_python_lacks_scipy(python_fmus, tmp_path):
    """The pythonfmu frame in OMSimulator with a Python that has no scipy: the run fails
    (rc ≠ 0) after the FMU's message naming the module and the fix, instead of returning the
    start as a result. OMSimulator aborts (rc 134) inside its logger when pythonfmu's wrapper logs
    the fatal status with no category; the FMU cannot avoid that (docs/errors.md)."""
    executable = os.environ.get("OMSIMULATOR")
    if not executable or not Path(executable).exists():
        pytest.skip("set OMSIMULATOR to OMSimulator's executable (.ci/run unpacks one when it has it)")
    without = tmp_path / "without"
    (without / "scipy").mkdir(parents=True)
    (without / "scipy" / "__init__.py").write_text("raise ImportError('No module named scipy')\n")
    script = tmp_path / "run.lua"
    script.write_text(
        'oms_newModel("m")\noms_addSystem("m.root", oms_system_wc)\n'
        f'oms_addSubModel("m.root.frame", "{python_fmus["FlexibleFrame"]}")\n'
        'oms_setResultFile("m", "out.csv")\noms_setStopTime("m", 0.1)\noms_setFixedStepSize("m.root", 0.005)\n'
        'oms_instantiate("m")\noms_initialize("m")\noms_simulate("m")\noms_terminate("m")\noms_delete("m")\n')
    host = subprocess.run([str(Path(sys.executable).with_name("gantry-cosim")), "host-env"], capture_output=True, text=True,
                          check=True).stdout
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    for line in host.splitlines():
        key, value = line.removeprefix("export ").split("=", 1)
        env[key] = value
    env["PYTHONPATH"] = f"{without}:{env.get('PYTHONPATH', '')}"
    out = subprocess.run([executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert out.returncode != 0, out.stdout[-2000:]
    assert "No module named scipy" in out.stdout + out.stderr and "pip install numpy scipy" in out.stdout + out.stderr
