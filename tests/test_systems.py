"""Systems written by other tools (SSP 1.0, OSP) run and studied like scenarios. The SSPs here
are written by hand in a style unlike our export: other component names ("Wagen", "Pendel"),
connectors in another order, a connection written input-first, parameters in a separate .ssv
with a prefix and in an inline set, ssd:Units, no annotations (so the step comes from --step)."""
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim_master import ScenarioError, load_scenario, run
from gantry_cosim.cli import main
from gantry_cosim.options import SCENARIOS

SSD_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
            'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="Prüfstand">')
CART_SSV = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet xmlns:ssv='
            '"http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="wagen">'
            '<ssv:Parameters><ssv:Parameter name="Wagen.M"><ssv:Real value="7.5"/></ssv:Parameter>'
            '<ssv:Parameter name="Wagen.F0"><ssv:Real value="3.0"/></ssv:Parameter></ssv:Parameters>'
            '</ssv:ParameterSet>')


def ssd(connections=None, extra_component="", cart_connectors=None, units='unit="m/s2"'):
    cart_connectors = cart_connectors or (f'<ssd:Connector name="F_ext" kind="input"><ssc:Real unit="N"/></ssd:Connector>'
                                          f'<ssd:Connector name="x" kind="output"><ssc:Real unit="m"/></ssd:Connector>'
                                          f'<ssd:Connector name="a" kind="output"><ssc:Real {units}/></ssd:Connector>')
    connections = connections if connections is not None else (
        '<ssd:Connection startElement="Pendel" startConnector="a_pivot" endElement="Wagen" endConnector="a"/>'
        '<ssd:Connection startElement="Pendel" startConnector="F_x" endElement="Wagen" endConnector="F_ext"/>')
    return (SSD_HEAD + '<ssd:System name="Prüfstand"><ssd:Elements>'
            '<ssd:Component name="Pendel" source="fmus/Pendulum.fmu">'
            '<ssd:Connectors><ssd:Connector name="theta" kind="output"><ssc:Real unit="rad"/></ssd:Connector>'
            '<ssd:Connector name="F_x" kind="output"><ssc:Real unit="N"/></ssd:Connector>'
            '<ssd:Connector name="a_pivot" kind="input"><ssc:Real unit="m/s2"/></ssd:Connector></ssd:Connectors>'
            '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            '<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>'
            '<ssv:Parameter name="theta0"><ssv:Real value="0.2"/></ssv:Parameter></ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>'
            '</ssd:Component>'
            '<ssd:Component name="Wagen" source="fmus/MassSpringDamper.fmu">'
            f'<ssd:Connectors>{cart_connectors}</ssd:Connectors>'
            '<ssd:ParameterBindings><ssd:ParameterBinding source="werte/wagen.ssv" prefix="Wagen."/>'
            '</ssd:ParameterBindings></ssd:Component>' + extra_component +
            f'</ssd:Elements><ssd:Connections>{connections}</ssd:Connections></ssd:System>'
            '<ssd:Units><ssc:Unit name="m/s2"><ssc:BaseUnit m="1" s="-2"/></ssc:Unit>'
            '<ssc:Unit name="m.s-2"><ssc:BaseUnit m="1" s="-2"/></ssc:Unit></ssd:Units>'
            '<ssd:DefaultExperiment startTime="0" stopTime="4"/></ssd:SystemStructureDescription>')


def archive(folder: Path, fmus: dict, text: str, extra: dict | None = None, ssv: str = CART_SSV) -> Path:
    path = folder / "pruefstand.ssp"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", text)
        z.writestr("werte/wagen.ssv", ssv)
        z.write(fmus["Pendulum"], "fmus/Pendulum.fmu")
        z.write(fmus["MassSpringDamper"], "fmus/MassSpringDamper.fmu")
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return path


def equivalent_toml(folder: Path, fmus: dict, algorithm: str) -> Path:
    """The same system as a scenario file (no order: both derive the same one)."""
    path = folder / "same.toml"
    path.write_text(f'''name = "same"
[simulation]
stop = 4.0
step = 0.005
algorithm = "{algorithm}"
[fmus.Pendel]
path = "{fmus['Pendulum']}"
parameters = {{ theta0 = 0.2 }}
[fmus.Wagen]
path = "{fmus['MassSpringDamper']}"
parameters = {{ M = 7.5, F0 = 3.0 }}
[[connections]]
from = "Wagen.a"
to = "Pendel.a_pivot"
[[connections]]
from = "Pendel.F_x"
to = "Wagen.F_ext"
''', encoding="utf-8")
    return path


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_hand_written_ssp_runs_as_its_scenario_with_the_ssv_parameters_in_effect(fmus, tmp_path, algorithm):
    ssp = archive(tmp_path, fmus, ssd())
    system = load_scenario(ssp, step=0.005, algorithm=algorithm)
    assert system.fmus["Wagen"].parameters == {"M": 7.5, "F0": 3.0}        # from werte/wagen.ssv, prefix removed
    assert system.simulation.stop == 4.0                                     # DefaultExperiment
    a = run(system)
    b = run(load_scenario(equivalent_toml(tmp_path, fmus, algorithm)))
    assert a.completed and b.completed
    for column in b.data.dtype.names:
        assert np.max(np.abs(a.data[column] - b.data[column])) <= 1e-12 * max(1.0, np.max(np.abs(b.data[column])))
    default = run(load_scenario(ssp, step=0.005, algorithm=algorithm, settings={"Wagen.M": 5.0, "Wagen.F0": 2.0}))
    assert np.max(np.abs(default.data["Wagen.x"] - a.data["Wagen.x"])) > 1e-3     # the .ssv changed the run


def test_the_cli_runs_an_ssp_records_what_is_asked_and_refuses_without_a_step(fmus, tmp_path, capsys):
    ssp = archive(tmp_path, fmus, ssd())
    assert main(["run", str(ssp), "--out", str(tmp_path / "no-step"), "--quiet"]) == 2
    assert "the system gives no communication step: give --step" in capsys.readouterr().err
    out = tmp_path / "r"
    assert main(["run", str(ssp), "--step", "0.01", "--algorithm", "jacobi", "--set", "Wagen.k=300",
                 "--output", "Wagen.x,Pendel.theta", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["runs"]["base"]["columns"]) == ["time", "Wagen.x", "Pendel.theta"]
    assert summary["fmus"]["Wagen"]["parameters"]["k"] == 300 and (out / "report.html").exists()


def test_a_scenario_layers_the_master_s_settings_on_an_ssp(fmus, tmp_path):
    """system = "x.ssp" plus what SSP cannot say (order, inputs_at, step, metrics): the paper's
    msd-pendulum scenario's run, bit for bit, from an SSP with the same parameters."""
    paper = load_scenario(SCENARIOS / "paper" / "msd-pendulum.toml", stop=4.0)
    text = ssd().replace('<ssv:Real value="0.2"/>', '<ssv:Real value="0.1"/>')
    ssp = archive(tmp_path, fmus, text, ssv=CART_SSV.replace("7.5", "5").replace("3.0", "2.0"))
    layered = tmp_path / "layered.toml"
    layered.write_text('system = "pruefstand.ssp"\nname = "layered"\n[simulation]\nstep = 0.005\n'
                       'algorithm = "gauss-seidel"\norder = ["Pendel", "Wagen"]\n[fmus.Wagen]\ninputs_at = "end"\n'
                       '[[metrics]]\nname = "peak"\nexpression = "Wagen.x"\n', encoding="utf-8")
    scenario = load_scenario(layered)
    a, b = run(scenario), run(paper)
    assert scenario.metrics[0].name == "peak"
    assert np.array_equal(a.data["Wagen.x"], b.data["cart.x"]) and np.array_equal(a.data["Pendel.theta"],
                                                                                   b.data["pendulum.theta"])


def test_our_exported_crane_ssp_and_osp_read_back_give_the_scenario_s_run(fmus, tmp_path):
    from cosim_master.interop.export import write_osp, write_ssp
    scenario = load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", algorithm="jacobi", stop=2.0)
    reference = run(scenario)
    for system in (write_ssp(scenario, tmp_path / "crane.ssp"), write_osp(scenario, tmp_path / "osp")):
        again = run(load_scenario(system, algorithm="jacobi", stop=2.0))
        assert again.completed, again.error
        for column in reference.data.dtype.names:
            scale = max(1e-300, float(np.max(np.abs(reference.data[column]))))
            assert np.max(np.abs(again.data[column] - reference.data[column])) / scale <= 1e-12, (system, column)


def test_validate_steps_on_an_ssp_recommends_what_it_does_on_the_scenario(fmus, tmp_path):
    ssp = archive(tmp_path, fmus, ssd())
    toml = equivalent_toml(tmp_path, fmus, "gauss-seidel")
    answers = []
    for name, source in (("ssp", ssp), ("toml", toml)):
        out = tmp_path / f"study-{name}"
        assert main(["validate-steps", str(source), "--steps", "0.02,0.01,0.005,0.0025", "--algorithms",
                     "gauss-seidel", "--stop", "4", "--tol", "0.05", "--out", str(out)]) == 0
        study = json.loads((out / "study.json").read_text())
        answers.append(({k: r and r["step"] for k, r in study["recommended"].items()},
                        study["cheapest"]["step"] if study["cheapest"] else None))
    assert answers[0][1] is not None and answers[0] == answers[1]


CASES = {
    "unknown component": (dict(connections='<ssd:Connection startElement="Wagen" startConnector="a" '
                                           'endElement="Karren" endConnector="x"/>'), "no component 'Karren'"),
    "unknown connector": (dict(connections='<ssd:Connection startElement="Wagen" startConnector="speed" '
                                           'endElement="Pendel" endConnector="a_pivot"/>'),
                          "component 'Wagen' has no connector 'speed'"),
    "variable the FMU lacks": (dict(cart_connectors='<ssd:Connector name="jerk" kind="output"><ssc:Real/>'
                                                    '</ssd:Connector>', connections=""),
                               "connector 'jerk': MassSpringDamper.fmu has no variable 'jerk'"),
    "units differ": (dict(units='unit="mm/s2"'), "units 'm/s2' and 'mm/s2' differ"),
    "transformation": (dict(connections='<ssd:Connection startElement="Wagen" startConnector="a" endElement='
                                        '"Pendel" endConnector="a_pivot"><ssc:LinearTransformation factor="2"/>'
                                        '</ssd:Connection>'), "LinearTransformation {'factor': '2'} is not applied"),
    "missing FMU": (dict(extra_component='<ssd:Component name="Dritter" source="fmus/Dritter.fmu"/>'),
                    "Component 'Dritter': source = 'fmus/Dritter.fmu' is not in the archive"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_bad_system_is_refused_naming_the_file_the_element_and_the_value(fmus, tmp_path, case, capsys):
    changes, expected = CASES[case]
    ssp = archive(tmp_path, fmus, ssd(**changes))
    assert main(["run", str(ssp), "--step", "0.01", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert expected in err and "pruefstand.ssp" in err and "SystemStructure.ssd" in err, err


@pytest.mark.parametrize("text, expected", [
    ("<ssd:SystemStructureDescription", "not well-formed XML"),
    ('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]><x>&b;</x>',
     "a DOCTYPE or ENTITY declaration is not accepted")])
def test_malformed_xml_and_entities_are_refused(fmus, tmp_path, text, expected):
    with pytest.raises(ScenarioError, match=expected):
        load_scenario(archive(tmp_path, fmus, text), step=0.01)


def test_an_archive_entry_outside_the_archive_is_refused(fmus, tmp_path):
    ssp = archive(tmp_path, fmus, ssd(), {"../../escaped.txt": "x"})
    with pytest.raises(ScenarioError, match="entry '../../escaped.txt' points outside the archive"):
        load_scenario(ssp, step=0.01)
    assert not (tmp_path.parent / "escaped.txt").exists()


OMS_SCRIPT = '''oms_setTempDirectory("./tmp")
oms_newModel("model")
oms_addSystem("model.root", oms_system_wc)
oms_addSubModel("model.root.cart", "MassSpringDamper.fmu")
oms_addSubModel("model.root.pendulum", "Pendulum.fmu")
oms_addConnection("model.root.cart.a", "model.root.pendulum.a_pivot")
oms_addConnection("model.root.pendulum.F_x", "model.root.cart.F_ext")
oms_setReal("model.root.cart.M", 6.0)
oms_setStopTime("model", 4.0)
oms_setFixedStepSize("model.root", 0.005)
oms_export("model", "oms.ssp")
oms_delete("model")
'''


def test_an_ssp_that_omsimulator_writes_runs_here(fmus, tmp_path):
    """OMSimulator's own export (its Lua API): components renamed resources/000N_name.fmu, parameter
    connectors, the step in its FixedStepMaster annotation, the stop in DefaultExperiment."""
    import os
    import shutil
    import subprocess
    executable = os.environ.get("OMSIMULATOR")
    if not executable or not Path(executable).is_file():
        pytest.skip("OMSimulator is not here (set OMSIMULATOR to its executable)")
    for name in ("MassSpringDamper", "Pendulum"):
        shutil.copy(fmus[name], tmp_path / f"{name}.fmu")
    (tmp_path / "export.lua").write_text(OMS_SCRIPT, encoding="utf-8")
    subprocess.run([executable, "export.lua"], cwd=tmp_path, env={}, capture_output=True, check=True, timeout=120)
    system = load_scenario(tmp_path / "oms.ssp", algorithm="jacobi")
    assert (system.simulation.step, system.simulation.stop) == (0.005, 4.0)
    toml = tmp_path / "same.toml"
    toml.write_text(f'[simulation]\nstop = 4.0\nstep = 0.005\nalgorithm = "jacobi"\n[fmus.cart]\npath = '
                    f'"{fmus["MassSpringDamper"]}"\nparameters = {{ M = 6.0 }}\n[fmus.pendulum]\npath = '
                    f'"{fmus["Pendulum"]}"\n[[connections]]\nfrom = "cart.a"\nto = "pendulum.a_pivot"\n'
                    '[[connections]]\nfrom = "pendulum.F_x"\nto = "cart.F_ext"\n', encoding="utf-8")
    a, b = run(system), run(load_scenario(toml))
    assert a.completed and np.array_equal(a.data["cart.x"], b.data["cart.x"])


def test_a_coupling_through_the_system_s_own_connector_is_followed(fmus, tmp_path):
    """Wagen.a drives the system connector "a_out", which drives Pendel.a_pivot; the pendulum's
    theta is also exposed at the boundary only: the same run as the direct connections."""
    through = ('<ssd:Connection startElement="Wagen" startConnector="a" endConnector="a_out"/>'
               '<ssd:Connection startConnector="a_out" endElement="Pendel" endConnector="a_pivot"/>'
               '<ssd:Connection startElement="Pendel" startConnector="theta" endConnector="theta_out"/>'
               '<ssd:Connection startElement="Pendel" startConnector="F_x" endElement="Wagen" endConnector="F_ext"/>')
    direct = run(load_scenario(archive(tmp_path, fmus, ssd()), step=0.005, algorithm="jacobi"))
    (tmp_path / "routed").mkdir()
    routed = load_scenario(archive(tmp_path / "routed", fmus, ssd(connections=through)), step=0.005,
                           algorithm="jacobi")
    assert sorted(str(c) for c in routed.connections) == ["Pendel.F_x -> Wagen.F_ext", "Wagen.a -> Pendel.a_pivot"]
    assert np.array_equal(run(routed).data["Wagen.x"], direct.data["Wagen.x"])
