"""The master end to end on built FMUs: scenario validation, verification system, failures."""
import json
import textwrap

import numpy as np
import pytest

from cosim_master import (CosimError, ScenarioError, load_scenario, output_folder, read_csv, run_scenario,
                          write_results)
from cosim_master.results.energy import balance, describe, energy_error
from cosim_master.results.folder import metric_value
from coupled_oscillators import OscillatorParameters, PendulumParameters, monolithic
from conftest import REPOSITORY

pytestmark = pytest.mark.fmu
MSD = REPOSITORY / "scenarios" / "paper" / "msd-pendulum.toml"
CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"


def write(tmp_path, text, fmus):
    """A scenario file in tmp_path; {msd}, {pendulum}, {payload}, {frame} become FMU paths."""
    path = tmp_path / "scenario.toml"
    paths = {"msd": fmus["MassSpringDamper"], "pendulum": fmus["Pendulum"], "payload": fmus["TrolleyPayload"],
             "frame": fmus["FlexibleFrame"]}
    for key, value in paths.items():
        text = text.replace("{" + key + "}", str(value))
    path.write_text(text)
    return path


GOOD = textwrap.dedent("""
    [simulation]
    stop = 1.0
    step = 0.01
    [fmus.cart]
    path = "{msd}"
    [fmus.pendulum]
    path = "{pendulum}"
    [[connections]]
    from = "cart.a"
    to = "pendulum.a_pivot"
    [[connections]]
    from = "pendulum.F_x"
    to = "cart.F_ext"
    [output]
    variables = ["cart.x", "pendulum.theta"]
""")


def test_msd_pendulum_cosimulation_agrees_with_monolithic_rk45(fmus):
    """Paper Fig 6. Gauss–Seidel, Newmark-β + RK4 at 5 ms; measured 1.2e-3 m on x (peak 0.074 m)
    and 0.031 rad on θ (peak 1.30 rad), first order in h (feedthrough of the rod pull)."""
    errors = []
    for h in (0.005, 0.0025):
        data = run_scenario(load_scenario(MSD, step=h))["base"].data
        ref = monolithic(OscillatorParameters(), PendulumParameters(), data["time"])
        errors.append((np.abs(data["cart.x"] - ref[:, 0]).max(), np.abs(data["pendulum.theta"] - ref[:, 2]).max()))
    assert errors[0][0] < 2e-3 and errors[0][1] < 0.05
    ratio = np.array(errors[0]) / np.array(errors[1])
    assert np.all((ratio > 1.8) & (ratio < 2.2)), ratio


def test_results_stream_into_a_locked_folder_with_units_and_summary(fmus, tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD, fmus))
    with output_folder(scenario.name, tmp_path / "out") as place:
        folder = place.path
        with pytest.raises(CosimError, match="in use by another run"):
            output_folder(scenario.name, folder, overwrite=True)
        results = run_scenario(scenario, folder=folder)
        summary = write_results(scenario, results, folder)
    data = read_csv(folder / "results.csv")
    assert len(data) == 101 and data["time"][-1] == pytest.approx(1.0)
    assert np.array_equal(data["cart.x"], results["base"].data["cart.x"])     # short run: nothing thinned
    assert (folder / "results.csv").read_text().splitlines()[0] == "time [s],cart.x [m],pendulum.theta [rad]"
    saved = json.loads((folder / "summary.json").read_text())
    assert saved["completed"] and saved["runs"]["base"]["steps"] == 100 and (folder / "recorded.png").exists()
    assert summary["runs"]["base"]["algorithm"] == "gauss-seidel"
    assert not (folder / ".cosim.lock").exists() and not list(folder.glob("*.tmp"))
    with pytest.raises(CosimError, match="already holds results"):
        output_folder(scenario.name, folder)
    with output_folder("again", root=tmp_path) as first:
        (first.path / "results.csv").write_text("")
    with output_folder("again", root=tmp_path) as second:
        assert second.path == tmp_path / "again-2"
    with output_folder("again", root=tmp_path, out=tmp_path / "again", overwrite=True) as replaced:
        assert replaced.entries() == []                      # --overwrite removes the earlier results


def test_every_scenario_problem_is_reported_at_once(fmus, tmp_path):
    bad = GOOD.replace("stop = 1.0", "stop = 1.0\nstpe = 2").replace("step = 0.01", "step = 0.003") \
        .replace('from = "cart.a"', 'from = "cart.F_ext"').replace('"pendulum.theta"]', '"pendulum.nothing"]')
    bad += '\n[fmus.ghost]\npath = "missing.fmu"\n'
    with pytest.raises(ScenarioError) as caught:
        load_scenario(write(tmp_path, bad, fmus))
    text = str(caught.value)
    for expected in ("simulation.stpe: unknown key", "step = 0.003: does not divide",
                     "'F_ext' is input, expected output", "no variable 'nothing'", "fmus.ghost.path",
                     "scenario.toml"):
        assert expected in text, text
    assert len(caught.value.problems) >= 5


@pytest.mark.parametrize("change, message", [
    (("step = 0.01", "step = -0.01"), "step = -0.01: must be > 0"),
    (("stop = 1.0", "stop = 0.0"), "stop = 0.0: must exceed start"),
    (('to = "pendulum.a_pivot"', 'to = "nobody.a_pivot"'), "no FMU instance 'nobody'"),
    (('to = "cart.F_ext"', 'to = "pendulum.a_pivot"'), "already driven by connections[0]"),
    (("[fmus.cart]", '[fmus.cart]\nparameters = { M = "heavy" }'), "'M' is of type Real"),
    (("[fmus.cart]", "[simulation.iteration]\nrelaxation = 2.0\n[fmus.cart]"), "relaxation = 2.0"),
    (("[output]", '[validation]\nenergy_held = "cart.x"\n[output]'),
     "validation.energy_held = 'cart.x': unknown column.* cart.x .parameters are instance.variable"),
])
def test_scenario_errors_name_key_and_value(fmus, tmp_path, change, message):
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(write(tmp_path, GOOD.replace(*change), fmus))


def test_shared_parameter_overridden_per_fmu_is_refused_naming_both_values():
    with pytest.raises(ScenarioError, match=r"payload.parameters.m_T = 60.0 disagrees .*parameters.m_T = 50.0"):
        load_scenario(CRANE, settings={"payload.m_T": 60.0})
    scenario = load_scenario(CRANE, settings={"m_T": 60.0})
    assert scenario.parameters_for("base")["frame"]["m_T"] == 60.0 == scenario.parameters_for("base")["payload"]["m_T"]


def test_failure_mid_run_keeps_partial_results_marked_incomplete(fmus, tmp_path):
    """A drive for 60 m slams the trolley into the end buffer: the payload flies at it (or the
    trolley leaves the girder); the step is refused with the value and the time named."""
    scenario = load_scenario(CRANE, settings={"payload.bb_distance": 60.0})
    result = run_scenario(scenario, runs=["base"])["base"]
    assert not result.completed and result.error.startswith("payload: fmi2DoStep failed at t = ")
    assert "half the rope" in result.error or "left the girder" in result.error, result.error
    assert 100 < len(result.data) < 4001
    assert result.iterations == len(result.data) - 1          # one per completed Gauss–Seidel step
    folder = tmp_path / "out"
    summary = write_results(scenario, {"base": result}, folder, plots=False)
    reached = summary["runs"]["base"]["simulated_time_s"]
    assert reached == pytest.approx(result.data["time"][-1]) and reached < 20.0
    assert summary["runs"]["base"]["real_time_factor"] == pytest.approx(reached / result.stepping_time)
    assert not summary["completed"] and (folder / "results.incomplete.csv").exists()
    assert not (folder / "results.csv").exists()
    assert len(read_csv(folder / "results.incomplete.csv")) == len(result.data)


def test_iterative_algorithm_refuses_fmus_without_state_handling(fmus, tmp_path, monkeypatch):
    from cosim_master.fmi.fmi2_slave import FmuSlave
    monkeypatch.setattr(FmuSlave, "can_get_state", property(lambda self: False))
    with pytest.raises(ScenarioError, match="needs canGetAndSetFMUstate"):
        run_scenario(load_scenario(write(tmp_path, GOOD, fmus), algorithm="iterative"))


def test_crane_flexible_and_rigid_runs_with_derived_columns(fmus, tmp_path):
    scenario = load_scenario(CRANE, stop=3.0)
    results = run_scenario(scenario)
    assert set(results) == {"base", "rigid"} and all(r.completed for r in results.values())
    rigid = results["rigid"].data
    assert np.all(rigid["frame.cp_v"] == 0.0) and np.any(results["base"].data["frame.cp_v"] < -1e-5)
    summary = write_results(scenario, results, tmp_path / "crane", plots=False)
    derived = read_csv(tmp_path / "crane" / "derived.csv")
    np.testing.assert_allclose(derived["delta_theta"], results["base"].data["payload.theta"] - rigid["payload.theta"])
    assert summary["completed"]


def test_figures_of_a_run_that_did_not_run_draw_what_is_there(fmus, tmp_path):
    """Ctrl-C during the base run leaves the rigid run out, and with it the derived rigid columns:
    energy_error.png draws the base's balance alone (its rigid series, a derived column, used to
    be looked up in the base run's data: ValueError, reported to the user as a bug)."""
    scenario = load_scenario(REPOSITORY / "scenarios" / "crane.toml", stop=0.3)
    results = run_scenario(scenario, runs=["base"])
    summary = write_results(scenario, results, tmp_path / "out")
    assert "energy_error.png" in summary["figures"] and "tension.png" in summary["figures"]
    assert not summary["failed_writes"]


def test_the_summary_says_whether_the_step_keeps_the_energy(fmus, tmp_path):
    """summary.json's energy_balance: the paper's 12 m move keeps its balance within 0.01 % of the
    energy it holds and receives (the released swing m g l (1 − cos θ0 cos φ0), θ0 = φ0 = 5°, plus
    the drive's largest work); 5000 kg parked on 10 m of a 1e7 N/m rope at 5 ms loses more than
    1 % of its swing within 20 s (the slack cable's re-tensioning, which the step does not
    resolve: docs/stability.md), and the summary says so."""
    swing = 1.0 - np.cos(np.radians(5.0)) ** 2
    paper = load_scenario(CRANE, stop=20.0)
    results = run_scenario(paper)
    found = write_results(paper, results, tmp_path / "paper", plots=False)["energy_balance"]["base"]
    drive = np.max(np.abs(results["base"].data["payload.drive_work"]))
    assert found["held"] == pytest.approx(1200.0 * 9.81 * 1.0 * swing + drive, rel=1e-9)
    assert found["within"] and 0.0 < found["fraction"] < 1e-4
    heavy = load_scenario(CRANE, stop=20.0, settings={"payload.profile": 0, "payload.x_T0": 6.0, "payload.k": 1e7,
                                                      "payload.m_p": 5000.0, "payload.l_p": 10.0})
    results = run_scenario(heavy)
    saved = write_results(heavy, results, tmp_path / "heavy", plots=False)
    found = json.loads((tmp_path / "heavy" / "summary.json").read_text())["energy_balance"]["base"]
    assert found == saved["energy_balance"]["base"] and not found["within"]
    assert found["held"] == pytest.approx(5000.0 * 9.81 * 10.0 * swing, rel=1e-9) and found["fraction"] > 0.01
    assert found["drift"] == -found["lowest"] > found["highest"]       # it loses energy (330 J; its peak +56 J)
    assert "(a loss above 1 %: this step does not keep the energy" in describe(found)


def test_the_printout_says_whether_a_run_lost_energy_or_created_it():
    """describe names the range of E − E0 and, above 1 % of the energy held, which way it went."""
    line = describe({"drift": 40.0, "lowest": -3.0, "highest": 40.0, "held": 100.0, "fraction": 0.4,
                     "within": False})
    assert "(from -3 to +40 J)" in line and "(energy created above 1 %" in line
    line = describe({"drift": 0.2, "lowest": -0.2, "highest": 0.1, "held": 100.0, "fraction": 0.002,
                     "within": True})
    assert line.endswith("0.2 % of the 100 J the system holds and receives") and "loss" not in line


def test_the_energy_balance_counts_the_frame_s_damping(fmus):
    """With Rayleigh damping (ζ = 0.02) the crane's balance E + D − E0 − W_drive − W_buffer adds the
    frame's dissipated work D, so it measures the same numerical error as the undamped run: the
    12 m move's first 13 s, measured 0.146 J against 0.221 J undamped, while D is 1.86 J (the balance
    without it was off by that much: 2.02 J over 20 s)."""
    runs = {}
    for zeta in (0.0, 0.02):
        scenario = load_scenario(CRANE, stop=13.0, settings={"frame.zeta": zeta})
        runs[zeta] = scenario, run_scenario(scenario, runs=["base"])["base"].data
    (undamped, plain), (damped, data) = runs[0.0], runs[0.02]
    dissipated = data["frame.dissipated"]
    assert np.all(plain["frame.dissipated"] == 0.0) and np.all(np.diff(dissipated) >= 0.0)
    drift = balance(damped, data)["drift"]
    assert dissipated[-1] > 1.0 and drift < 0.2 * dissipated[-1]
    assert drift < 1.5 * balance(undamped, plain)["drift"]
    without = energy_error(damped.validation.energy_tree, data) - dissipated
    assert np.max(np.abs(without)) > 0.5 * dissipated[-1]


def test_the_slack_fraction_is_the_free_flight_s_share_of_a_bounce(fmus):
    """Hung from a rigid girder at 3 times its static stretch δ_s = m_p g / k, the payload bounces
    as δ = δ_s (1 + 2 cos ωt) until δ = 0 (ωt = 2π/3), flies free for 2√3/ω (it left at √3 g/ω)
    and is caught at δ = 0: slack 2√3 / (2√3 + 4π/3) = 0.4527 of the time. The crane's metric
    counts the samples with zero tension; 40 bounces of 106 samples each: within half a sample per
    bounce (measured 7e-5 off)."""
    k, m_p = 2.5e5, 1200.0
    scenario = load_scenario(CRANE, stop=21.2, settings={
        "frame.rigid": True, "payload.profile": 0, "payload.x_T0": 6.0, "payload.theta0": 0.0, "payload.phi0": 0.0,
        "payload.k": k, "payload.m_p": m_p, "payload.delta0": 3.0 * m_p * 9.81 / k})
    result = run_scenario(scenario, runs=["base"])["base"]
    metric = next(m for m in scenario.metrics if m.name == "slack_fraction")
    exact = 2.0 * np.sqrt(3.0) / (2.0 * np.sqrt(3.0) + 4.0 * np.pi / 3.0)
    assert result.completed and abs(metric_value(metric, result) - exact) < 0.5 * 0.005 / 0.5302


def test_crane_iterative_coupling_equals_gauss_seidel(fmus):
    """The payload takes the girder point as the state at the step's start (inputs_at =
    "start"), so iterating only converges the frame's inputs: the result is the paper's
    Gauss–Seidel step, with the same FMU files and parameters."""
    iterative = load_scenario(CRANE, stop=1.0, algorithm="iterative")
    serial = load_scenario(CRANE, stop=1.0)
    assert iterative.parameters_for("base") == serial.parameters_for("base")
    a = run_scenario(iterative, runs=["base"])["base"]
    b = run_scenario(serial, runs=["base"])["base"]
    assert a.completed and a.iterations > a.steps
    for name in ("payload.theta", "frame.cp_v"):
        scale = np.abs(b.data[name]).max()
        assert np.abs(a.data[name] - b.data[name]).max() < 1e-8 * scale, name


def test_an_explicit_setting_wins_under_every_algorithm(fmus):
    for algorithm in ("jacobi", "gauss-seidel", "iterative"):
        scenario = load_scenario(CRANE, algorithm=algorithm, settings={"frame.rho_inf": 0.5})
        assert scenario.parameters_for("base")["frame"]["rho_inf"] == 0.5


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_crane_one_step_exchange_is_stable_at_small_steps(fmus, algorithm):
    """The 20 s, 12 m run completes at 5 and 1.25 ms with the same FMU parameters."""
    for h in (0.005, 0.00125):
        result = run_scenario(load_scenario(CRANE, step=h, algorithm=algorithm), runs=["base"])["base"]
        assert result.completed, (h, result.error)


def test_crane_jacobi_with_linear_extrapolation_is_stable(fmus):
    """The payload's values for the frame are extrapolated; the girder point it takes as its
    start state is never (connection extrapolation = 0)."""
    scenario = load_scenario(CRANE, algorithm="jacobi", extrapolation=1)
    orders = {c.target[1]: c.extrapolation for c in scenario.connections}
    assert orders["a0_v"] == 0 and orders["s_v"] == 0 and orders["load_y"] is None and orders["xdd_T"] is None
    result = run_scenario(scenario, runs=["base"])["base"]
    assert result.completed, result.error


def test_without_an_output_table_every_real_output_is_recorded(fmus, tmp_path):
    text = GOOD.replace('[output]\nvariables = ["cart.x", "pendulum.theta"]\n', "")
    scenario = load_scenario(write(tmp_path, text, fmus))
    expected = [f"{n}.{v.name}" for n, spec in scenario.fmus.items() for v in spec.interface.model.modelVariables
                if v.causality == "output"]
    assert scenario.outputs == expected and "cart.energy" in expected and "pendulum.theta" in expected
    integer = '[simulation]\nstop = 1.0\nstep = 0.01\n[fmus.payload]\npath = "{payload}"\n' \
              '[output]\nvariables = ["payload.x_T", "payload.profile"]\n'
    with pytest.raises(ScenarioError, match="'payload.profile' is Integer; only Real variables are recorded"):
        load_scenario(write(tmp_path, integer, fmus))


def test_errors_cross_a_process_pool_intact():
    """Studies run in worker processes: their errors are pickled back whole, not as text."""
    import pickle
    from cosim_master import ScenarioError, SlaveError
    scenario = pickle.loads(pickle.dumps(ScenarioError(["a = 1: bad", "b = 2: worse"], "x.toml")))
    assert scenario.problems == ["a = 1: bad", "b = 2: worse"] and str(scenario).startswith("x.toml: ")
    slave = pickle.loads(pickle.dumps(SlaveError("frame", "doStep", 1.5, ["slack"], fatal=True)))
    assert (slave.instance, slave.time, slave.messages, slave.fatal) == ("frame", 1.5, ["slack"], True)
    assert str(slave) == "frame: doStep fatal error at t = 1.5 s: slack"
