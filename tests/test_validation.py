"""Step-size study: known orders, recommendations that hold, the monolithic reference,
adaptive stepping, bad requests, unstable runs."""
import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from cosim_master import ScenarioError, load_scenario, run_scenario
from conftest import REPOSITORY
from gantry_cosim.references import parameter_values
from gantry_cosim.monolithic import crane_run
from gantry_cosim.step_study import validate_steps

pytestmark = pytest.mark.fmu
TWO_MASS = REPOSITORY / "scenarios" / "two-mass.toml"
CRANE = REPOSITORY / "scenarios" / "crane.toml"


def exact_two_mass(times, kc=100.0, dc=1.0):
    A = np.array([[0, 1, 0, 0], [-(10 + kc), -dc, kc, dc], [0, 0, 0, 1], [kc, dc, -(1000 + kc), -dc]])
    return np.array([expm(A * t) @ np.array([1.0, 0, 0, 0]) for t in times])


def by(report, algorithm, p):
    return {r["step"]: r for r in report["runs"] if r["algorithm"] == algorithm and r["extrapolation"] == p}


def test_study_recovers_known_orders_and_its_recommendation_holds(fmus, tmp_path):
    report = validate_steps(TWO_MASS, steps=(0.004, 0.002, 0.001), algorithms=("jacobi",), extrapolations=(0, 1),
                            tolerance=0.01, out=tmp_path, log=lambda m: None)
    for p, expected in ((0, 1.0), (1, 2.0)):
        orders = [r["observed_order"]["left.x"] for r in by(report, "jacobi", p).values() if r["observed_order"]]
        assert np.allclose(orders, expected, atol=0.1), (p, orders)
        est = by(report, "jacobi", p)[0.002]["richardson_error"]["left.x"]
        true = by(report, "jacobi", p)[0.002]["metrics"]["left.x"]["max"]
        assert 0.5 < est / true < 2.0                        # Richardson estimate without a reference
    step = report["recommended"]["jacobi (p=1)"]["step"]
    data = run_scenario(load_scenario(TWO_MASS, step=step, algorithm="jacobi", extrapolation=1))["base"].data
    ref = exact_two_mass(data["time"])
    for k, name in ((0, "left.x"), (2, "right.x")):
        assert np.max(np.abs(data[name] - ref[:, k])) <= 0.01 * np.max(np.abs(ref[:, k]))
    assert (tmp_path / "study.md").exists() and (tmp_path / "study.png").exists()


def test_unstable_runs_are_reported_not_raised(fmus, tmp_path):
    """A 1e4 N/m coupling spring makes the delayed Jacobi exchange diverge at 20 and 10 ms."""
    report = validate_steps(TWO_MASS, steps=(0.02, 0.01, 0.00025), algorithms=("jacobi",), tolerance=0.05,
                            out=tmp_path, settings={"k_c": 1e4}, log=lambda m: None)
    runs = by(report, "jacobi", 0)
    assert runs[0.02]["unstable"] and runs[0.01]["unstable"] and "diverged" in runs[0.02]["error"]
    assert not runs[0.00025]["unstable"]
    assert "unstable" in (tmp_path / "study.md").read_text()
    # the diverged runs have no energy drift nor order: null in strict JSON, never NaN
    strict = json.loads((tmp_path / "study.json").read_text(),
                        parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert strict["runs"][0]["energy_drift_J"] is None or math.isfinite(strict["runs"][0]["energy_drift_J"])


@pytest.mark.parametrize("kwargs, message", [
    (dict(steps=(0.01, 0.005)), "needs at least three"),
    (dict(steps=(0.01, -0.005, 0.001)), "-0.005 must be > 0"),
    (dict(tolerance=0.0), "--tol = 0.0"),
    (dict(algorithms=("leapfrog",)), "unknown algorithm 'leapfrog'"),
    (dict(steps=(0.01, 0.003, 0.001)), "0.003 does not divide"),
])
def test_bad_study_requests_fail_before_anything_runs(fmus, tmp_path, kwargs, message):
    args = dict(steps=(0.004, 0.002, 0.001), out=tmp_path, log=lambda m: None) | kwargs
    with pytest.raises(ScenarioError, match=message):
        validate_steps(TWO_MASS, **args)
    assert not (tmp_path / "study.json").exists()


def test_iteration_needs_state_handling(fmus, tmp_path, monkeypatch):
    from cosim_master.studies.validation import Variant, check_study
    scenario = load_scenario(TWO_MASS)
    monkeypatch.setattr(scenario.fmus["left"].interface.model.coSimulation, "canGetAndSetFMUstate", False)
    with pytest.raises(ScenarioError, match="iterative needs FMU state rollback.*left"):
        check_study((0.004, 0.002, 0.001), [Variant("iterative")], 0.01, scenario)


def crane_values(**payload):
    scenario = load_scenario(CRANE)
    fv = parameter_values(scenario, "FlexibleFrame")[1]
    pv = parameter_values(scenario, "TrolleyPayload")[1] | payload
    return fv, pv


def test_monolithic_crane_conserves_energy_without_drive_or_damping():
    fv, pv = crane_values(profile=0, x_T0=4.0)
    data = crane_run(fv, pv, 0.001, 2.0, every=10)
    energy = data["payload.energy"] + data["frame.energy"]
    swing = 0.5 * pv["m_p"] * (pv["l_p"] * 3.0 * pv["theta0"]) ** 2        # ~ swing kinetic energy scale
    # measured 1.1e-5 J over 2 s (iteration tolerance 1e-12 and Newmark's exact energy balance)
    assert np.ptp(energy) < 1e-4 * swing


def test_monolithic_crane_converges_and_cosimulation_approaches_it(fmus):
    """Its own difference halves with h (order ≥ 1: element crossings make N'' jump), and the
    co-simulation's error against it falls as the communication step shrinks."""
    fv, pv = crane_values()
    t_end = 2.0
    refs = {h: crane_run(fv, pv, h, t_end, every=int(round(0.01 / h))) for h in (0.001, 0.0005, 0.00025)}
    d1 = np.abs(refs[0.001]["payload.theta"] - refs[0.0005]["payload.theta"]).max()
    d2 = np.abs(refs[0.0005]["payload.theta"] - refs[0.00025]["payload.theta"]).max()
    assert np.log2(d1 / d2) > 0.9
    errors = []
    for h in (0.01, 0.005, 0.0025):
        data = run_scenario(load_scenario(CRANE, step=h, stop=t_end), runs=["base"])["base"].data
        ref = refs[0.00025]                            # compared on its 10 ms grid (common points)
        errors.append(np.abs(np.interp(ref["time"], data["time"], data["payload.theta"]) - ref["payload.theta"]).max())
    assert errors[0] > errors[1] > errors[2] and errors[2] > 10 * d2


def test_adaptive_stepping_controls_the_error_of_a_known_solution(fmus):
    results = {}
    for rel_tol in (1e-3, 1e-4):
        scenario = load_scenario(TWO_MASS, algorithm="adaptive",
                                 settings={"simulation.adaptive": {"rel_tol": rel_tol, "abs_tol": 1e-7,
                                                                   "max_step": 0.05}})
        r = run_scenario(scenario)["base"]
        ref = exact_two_mass(r.data["time"])
        results[rel_tol] = (np.max(np.abs(r.data["left.x"] - ref[:, 0])), len(r.data), r.rejected)
    (e_loose, n_loose, rej_loose), (e_tight, n_tight, _) = results[1e-3], results[1e-4]
    # the global error is a few tens of local tolerances (measured 1.3e-2 and 6.1e-3); tightening
    # the tolerance 10× costs more steps and cuts it by 2.2× (√10 ≈ 3.2 asymptotically for a
    # first-order exchange with h ∝ tol^½)
    assert e_loose < 0.05 and e_tight < 0.01
    assert e_tight < e_loose / 1.8 and n_tight > n_loose and rej_loose > 0


def test_steps_unstable_over_the_horizon_are_marked_and_never_recommended(fmus, tmp_path):
    """5000 kg on 10 m of a steel rope (k = 1e8 N/m), the trolley parked: run 60 s, Jacobi with
    held inputs diverges at every step (measured: the trolley thrown off the girder at 0.87 s at
    5 ms, 3.46 s at 2.5 ms; docs/stability.md) while Gauss–Seidel at 5 ms stays bounded (the
    loss of the slack cable's re-tensioning, 1.83e3 J, then no growth)."""
    scenario = tmp_path / "stiff.toml"
    scenario.write_text(f'extends = "{REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"}"\n'
                        "[fmus.payload]\nparameters = { profile = 0, x_T0 = 6.0, k = 1e8, m_p = 5000.0, l_p = 10.0 }\n"
                        "[validation]\nhorizon = 60.0\nuntil = 2.0\n")
    report = validate_steps(scenario, steps=(0.01, 0.005, 0.0025), algorithms=("gauss-seidel", "jacobi"),
                            stop=2.0, out=tmp_path / "out", log=lambda m: None)
    jacobi, serial = by(report, "jacobi", 0), by(report, "gauss-seidel", 0)
    for h in (0.01, 0.005):
        assert jacobi[h]["unstable"] and jacobi[h]["long_run"]["verdict"] == "unstable"
        assert jacobi[h]["long_run"]["energy_end"] > 1e4 or jacobi[h]["long_run"]["end"] < 60.0
    assert not serial[0.005]["unstable"] and serial[0.005]["long_run"]["verdict"] == "stable"
    assert report["recommended"]["jacobi (p=0)"] is None
    assert "unstable over 60 s" in (tmp_path / "out" / "study.md").read_text()


def test_the_energy_drift_is_relative_to_the_energy_the_run_holds(fmus, tmp_path):
    """Parked, released from θ0 = 0.1 rad and the default φ0, no drive (energy_scale ≡ 0): each
    step's relative drift is its drift over the swing's m g l (1 − cos θ0 cos φ0), computed here
    from the parameters (before, it was divided by max |energy_scale| or else by 1 J)."""
    scenario = tmp_path / "release.toml"
    scenario.write_text(f'extends = "{CRANE}"\n'
                        "[fmus.payload]\nparameters = { profile = 0, x_T0 = 6.0, theta0 = 0.1 }\n")
    report = validate_steps(scenario, steps=(0.01, 0.005, 0.0025), algorithms=("gauss-seidel",), stop=2.0,
                            out=tmp_path / "out", log=lambda m: None)
    _, p = parameter_values(load_scenario(scenario), "TrolleyPayload")
    swing = p["m_p"] * p["g"] * p["l_p"] * (1.0 - math.cos(p["theta0"]) * math.cos(p["phi0"]))
    for run in by(report, "gauss-seidel", 0).values():
        assert run["energy_drift_J"] > 0
        assert run["energy_drift_relative"] == pytest.approx(run["energy_drift_J"] / swing, rel=1e-9)


def _two_mass_with(tmp_path, reference):
    """The two-mass scenario with [validation] reference = ``reference`` ("" for none)."""
    text = TWO_MASS.read_text().replace('reference = "two-mass"', f'reference = "{reference}"' if reference else "")
    path = tmp_path / "two-mass.toml"
    path.write_text(text.replace("../build/fmus/", str(REPOSITORY / "build" / "fmus") + "/"))
    return path


def _strict(text):
    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


LADDER = (0.008, 0.004, 0.002, 0.001, 0.0005)


def test_a_reference_csv_on_its_own_grid_gives_the_errors_of_the_exact_solution(fmus, tmp_path):
    times = np.linspace(0.0, 2.0, 3001)                  # not the communication grid
    exact = exact_two_mass(times)
    csv = tmp_path / "reference.csv"
    csv.write_text("time [s],left.x [m],right.x [m]\n" + "".join(
        f"{t:.17g},{a:.17g},{b:.17g}\n" for t, a, b in zip(times, exact[:, 0], exact[:, 2])))
    from_csv = validate_steps(_two_mass_with(tmp_path, "reference.csv"), steps=LADDER, algorithms=("jacobi",),
                              extrapolations=(1,), out=tmp_path / "csv", log=lambda m: None)
    built_in = validate_steps(TWO_MASS, steps=LADDER, algorithms=("jacobi",), extrapolations=(1,),
                              out=tmp_path / "built-in", log=lambda m: None)
    for h, run in by(from_csv, "jacobi", 1).items():   # interpolation error of a 0.67 ms grid: < 1e-4
        for v in ("left.x", "right.x"):
            true = by(built_in, "jacobi", 1)[h]["metrics"][v]["max"]
            assert abs(run["metrics"][v]["max"] - true) <= 1e-4 + 0.02 * true
    assert ({k: r["step"] for k, r in from_csv["recommended"].items()}
            == {k: r["step"] for k, r in built_in["recommended"].items()})
    _strict((tmp_path / "csv" / "study.json").read_text())


def test_without_a_reference_the_study_recommends_from_estimates_that_hold(fmus, tmp_path):
    free = validate_steps(_two_mass_with(tmp_path, ""), steps=LADDER, algorithms=("jacobi", "gauss-seidel"),
                          extrapolations=(0, 1), out=tmp_path / "free", log=lambda m: None)
    report = (tmp_path / "free" / "study.md").read_text()
    assert "No reference: every error below is an estimate" in report and "reference solve" not in report
    assert "≈" in report
    _strict((tmp_path / "free" / "study.json").read_text())
    for label, rec in free["recommended"].items():
        assert rec is not None, label
        algorithm, p = label.split(" (p=")
        data = run_scenario(load_scenario(TWO_MASS, step=rec["step"], algorithm=algorithm,
                                          extrapolation=int(p.rstrip(")"))))["base"].data
        ref = exact_two_mass(data["time"])                 # independent: the matrix exponential
        for k, name in ((0, "left.x"), (2, "right.x")):
            assert np.max(np.abs(data[name] - ref[:, k])) <= 0.01 * np.max(np.abs(ref[:, k])), (label, name)
        # not needlessly small: at most one rung below the largest step that truly meets 1 %
        assert rec["step"] >= min(LADDER) and rec["step"] >= 0.001 * (1 if int(p.rstrip(")")) else 0.5)


@pytest.mark.parametrize("content, message", [
    ("t,left.x\n0,1\n2,1\n", "the first column must be time"),
    ("time,left.x [m]\n0,1\n2,1\n", "no column for right.x"),
    ("time,left.x [mm],right.x\n0,1,0\n2,1,0\n", "column left.x is in 'mm', the variable in 'm'"),
    ("time,left.x,right.x\n0,1,0\n1,1,0\n", "covers [0, 1] s, not the compared [0, 2] s"),
    ("time,left.x,right.x\n0,1,0\n2,nan,0\n", "non-finite values in left.x")])
def test_a_bad_reference_csv_is_refused_naming_the_file_and_the_problem(fmus, tmp_path, content, message):
    (tmp_path / "reference.csv").write_text(content)
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate_steps(_two_mass_with(tmp_path, "reference.csv"), steps=LADDER[:3], algorithms=("jacobi",),
                       out=tmp_path / "o", log=lambda m: None)


def test_a_run_estimates_its_own_coupling_error_within_a_factor_of_the_true_one(fmus, tmp_path):
    """run --estimate-error: 2 |y(h) − y(h/2)| against the exact two-mass solution. Jacobi p = 0
    is first order, so the estimate should be close (measured 0.9-1.1 of the true error)."""
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--out", str(tmp_path / "r"),
                          "--estimate-error", "--quiet"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    estimated = summary["error_estimate"]["variables"]
    from cosim_master import read_csv
    data = read_csv(tmp_path / "r" / "results.csv")
    exact = exact_two_mass(data["time"])
    for k, name in ((0, "left.x"), (2, "right.x")):
        true = float(np.max(np.abs(data[name] - exact[:, k])))
        assert 0.7 < estimated[name]["max"] / true < 1.4, (name, estimated[name]["max"], true)
    assert (tmp_path / "r" / "error_estimate.png").exists() and (tmp_path / "r" / "half-step" / "results.csv").exists()


def test_without_a_horizon_each_run_is_checked_for_growth_over_its_own_length(fmus, tmp_path):
    """No [validation] horizon and no energy: each run but the finest gets a verdict from its
    difference to the next finer run over its own length. On the damped two-mass benchmark
    nothing grows faster than linearly (measured up to 94 % difference at 40 ms, saturating)."""
    report = validate_steps(_two_mass_with(tmp_path, ""), steps=(0.04, 0.02, 0.01, 0.005), algorithms=("jacobi",),
                            out=tmp_path / "o", log=lambda m: None)
    runs = by(report, "jacobi", 0)
    assert runs[0.005]["long_run"] is None
    assert all(runs[h]["long_run"]["verdict"] == "stable" and not runs[h]["unstable"] for h in (0.04, 0.02, 0.01))


def test_a_difference_growing_exponentially_marks_the_run_unstable():
    """own_horizon_check on synthetic runs: y(h) − y(h/2) = 0.02 e^t grows past the 1 %
    tolerance, faster than linearly; a difference that only grows linearly is not flagged."""
    from gantry_cosim.step_study import own_horizon_check
    from cosim_master.scenario.model import Validation
    from cosim_master.studies.validation import LadderRun, Variant
    t = np.linspace(0.0, 5.0, 501)

    def ladder(extra):
        runs = []
        for h, y in ((0.01, np.sin(t) + extra), (0.005, np.sin(t))):
            data = np.rec.fromarrays([t, y], names=["time", "a.y"])
            runs.append(LadderRun(Variant("jacobi"), h, True, None, 1.0, 1.0, 1, 0, data=data))
        own_horizon_check(runs, ["a.y"], Validation(), 0.01, 5.0)
        return runs[0]
    growing = ladder(0.02 * np.exp(t))
    assert growing.unstable and growing.long_run["verdict"] == "unstable" and growing.long_run["growth_rate"] > 0.5
    linear = ladder(0.004 * t)
    assert not linear.unstable and linear.long_run["verdict"] == "stable"
