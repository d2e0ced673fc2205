"""The long-run stability study: its verdicts on known series, limits declared by scenarios,
and a short study through the FMUs."""
import json

import numpy as np
import pytest

from conftest import REPOSITORY
from cosim_master import ScenarioError, load_scenario
from cosim_master.studies.stability import (classify, largest_stable_steps, load_study, long_run, run_study,
                                           write_report)

CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"


def test_linear_drift_is_stable_and_exponential_growth_is_not():
    """The verdict rests on the growth rate of the error's envelope beyond linear drift, which
    for these series is known: 0 for a line, −1/t for a bounded error, μ − 1/t for e^{μt} (the
    fit over the second half, t from 100 to 200 s: 1/t between 0.005 and 0.01). A divergence
    that saturated before the second half (a payload thrown about on a slack rope: Jacobi with a
    1e7 N/m rope at 5 ms, 2.2 J at 9 s, 5.5e3 J at 30 s, 1.5e4 J at 60 s) grew steadily in a
    quarter of the run: unstable; a loss (energy removed, not created) is not, even one that
    deepens faster than linearly (a heavy payload's slack re-tensioning at steps that resolve
    more of it: 2500 kg on 5 m of a 2e6 N/m rope, Jacobi at 2.5 ms, −2.3 J over 1000 s)."""
    t = np.linspace(0, 200, 2001)
    line = classify(t, 0.01 * t, 200, True)
    assert line["verdict"] == "stable" and abs(line["growth_rate"]) < 1e-9 and line["energy_end"] == pytest.approx(2.0)
    bounded = classify(t, 1 + np.sin(t), 200, True)
    assert bounded["verdict"] == "stable" and -0.01 < bounded["growth_rate"] < -0.005
    assert bounded["doubling"] is None and line["doubling"] is None
    growing = classify(t, 1e-3 * np.exp(0.05 * t), 200, True)
    assert growing["verdict"] == "unstable" and 0.04 < growing["growth_rate"] < 0.045
    assert growing["energy_end"] / growing["energy_half"] == pytest.approx(np.e**5)
    slow = classify(t, 0.01 * t + 1e-4 * np.exp(0.03 * t), 200, True)    # e(T) = 2.2 e(T/2): a ratio passes it
    assert slow["energy_end"] < 2.5 * slow["energy_half"] and slow["verdict"] == "unstable"
    drift = classify(t, 0.01 * t * (1 + 0.1 * np.sin(3 * t)), 200, True)   # a wobbling line
    assert drift["verdict"] == "stable" and drift["doubling"] > 200
    assert classify(t[:500], 0.01 * t[:500], 200, False)["verdict"] == "unstable"       # stopped early
    saturated = classify(t, np.minimum(1e-3 * np.exp(0.15 * t), 1e4), 200, True)   # flat from 107 s on
    assert saturated["growth_rate"] < 0 and saturated["verdict"] == "unstable"       # grew ×1800 in 50-100 s
    loss = classify(t, -0.01 * t - 50.0 * (t > 60), 200, True)       # a loss in the second quarter, then drift
    assert loss["verdict"] == "stable"
    crossing = classify(t, np.minimum(0.01 * (t - 45.0), 0.55), 200, True)   # through zero, then bounded: the
    assert crossing["verdict"] == "stable"                         # energy created grows from nothing, the error not
    losing = classify(t, -(0.01 * t + 1e-4 * np.exp(0.03 * t)), 200, True)    # ``slow`` as a loss
    assert losing["growth_rate"] == pytest.approx(slow["growth_rate"]) and losing["verdict"] == "stable"
    rising = classify(t, -0.5 + 1e-3 * np.exp(0.05 * t), 200, True)    # out of a loss: energy created after T/2
    assert rising["verdict"] == "unstable"


def test_a_drift_that_began_as_a_small_loss_is_not_growth():
    """A linear drift through zero (−0.006 J to +0.022 J over 1000 s, as 1230 kg on 1.32 m of
    7.7e7 N/m under Gauss–Seidel at 1.25 ms) has λ > 0: its envelope over t climbs towards the
    drift's slope. Its rises are even, so it is stable; a growth of the same size whose rises
    grow (e^{0.004 t} on the drift) stays unstable."""
    t = np.linspace(0, 1000, 20001)
    offset = -0.006 + 2.8e-5 * t + 5e-4 * np.sin(2 * np.pi * t / 1.7)
    verdict = classify(t, offset, 1000, True)
    assert verdict["growth_rate"] > 3e-4 and verdict["verdict"] == "stable"
    growing = classify(t, offset + 1e-3 * (np.exp(0.004 * t) - 1.0), 1000, True)
    assert growing["verdict"] == "unstable"


def test_a_run_that_created_a_tenth_of_the_energy_it_holds_is_unstable():
    """A divergence that saturates in the run's first quarter has no growth left to measure:
    60 J created in the first 20 s of 200, flat after, reads stable from its shape alone; with
    the energy the system holds known it is unstable from 500 J on (more than 10 % created),
    stable from 600 J. Lost energy never counts (a loss of 60 J of 100 J held), nor a spike in
    one sample (a stiff rope's strain sampled against the other unit's girder point)."""
    t = np.linspace(0, 200, 2001)
    early = 60.0 * np.minimum(t / 20.0, 1.0) ** 3
    assert classify(t, early, 200, True)["verdict"] == "stable"
    held = {h: classify(t, early, 200, True, h) for h in (500.0, 600.0, 0.0, None)}
    assert held[500.0]["verdict"] == "unstable" and held[500.0]["energy_kept"] == pytest.approx(60.0)
    assert [held[h]["verdict"] for h in (600.0, 0.0, None)] == ["stable"] * 3
    assert classify(t, -early, 200, True, 100.0)["verdict"] == "stable"
    spike = np.where(np.arange(len(t)) % 100 == 50, 1000.0, 0.01 * t)
    assert classify(t, spike, 200, True, 500.0)["verdict"] == "stable"


@pytest.mark.fmu
def test_a_payload_thrown_about_by_its_swing_is_unstable_by_the_energy_it_created(fmus, tmp_path):
    """Jacobi with held inputs at 2.5 ms, 1282 kg released from 0.2 rad on 0.5 m of a 3e7 N/m rope
    (beyond the crane's limits): the slack rope throws the trolley about and the run creates
    energy that saturates within seconds, which the growth tests miss; it holds the swing's
    m g l (1 − cos θ0 cos φ0) (computed here; φ0 = 5°), and creates more than ten times that."""
    from cosim_master.studies.validation import Variant
    case = {"payload.profile": 0, "payload.x_T0": 6.0, "payload.k": 3e7, "payload.m_p": 1282.0,
            "payload.l_p": 0.5, "payload.theta0": 0.2}
    row = long_run(CRANE, case, Variant("jacobi", 0), 0.0025, 30.0)
    swing = 1282.0 * 9.81 * 0.5 * (1.0 - np.cos(0.2) * np.cos(np.radians(5.0)))
    assert row["completed"] and row["energy_held"] == pytest.approx(swing, rel=1e-3)
    assert row["verdict"] == "unstable" and row["energy_kept"] > 10.0 * swing
    assert classify(*map(np.array, row["series"]), 30.0, True)["verdict"] == "stable"     # without it
    study = load_study(REPOSITORY / "scenarios" / "studies" / "crane-stability.toml")
    write_report(study, [{"case": "thrown", "scheme": "jacobi p=0", "step": 0.0025, **row}], tmp_path)
    line = next(x for x in (tmp_path / "stability.md").read_text().splitlines() if x.startswith("| thrown"))
    assert "| unstable |" in line and "J held" in line


def test_largest_stable_step_needs_every_smaller_step_stable():
    rows = [{"case": "c", "scheme": "s", "step": h, "verdict": v}
            for h, v in ((0.01, "unstable"), (0.005, "stable"), (0.0025, "stable"))]
    assert largest_stable_steps(rows) == {("c", "s"): 0.005}
    rows[2]["verdict"] = "unstable"
    assert largest_stable_steps(rows) == {("c", "s"): None}


def write_limit(tmp_path, when):
    path = tmp_path / "limited.toml"
    path.write_text(f'extends = "{CRANE}"\nreplace = ["limits"]\n[[limits]]\nalgorithm = "jacobi"\nextrapolation = 0\n'
                    f'when = "{when}"\nmax_step = 0.0025\nsource = "a study"\n')
    return path


@pytest.mark.fmu
def test_a_run_beyond_a_declared_limit_is_refused_before_it_starts(fmus, tmp_path):
    path = write_limit(tmp_path, "payload.k > 5e5")
    with pytest.raises(ScenarioError, match=r"simulation.step = 0.005: jacobi \(extrapolation 0\) needs step ≤ "
                                            r"0.0025 s here when payload.k > 5e5 \(measured: a study\)"):
        load_scenario(path, algorithm="jacobi", settings={"payload.k": 1e6})
    load_scenario(path, algorithm="jacobi")                                     # the default cable: allowed
    load_scenario(path, algorithm="jacobi", extrapolation=1, settings={"payload.k": 1e6})   # another scheme
    load_scenario(path, algorithm="jacobi", step=0.0025, settings={"payload.k": 1e6})     # within the limit
    with pytest.raises(ScenarioError, match="limits\\[0\\].when = 'payload.nope > 1'"):
        load_scenario(write_limit(tmp_path, "payload.nope > 1"))


@pytest.mark.fmu
def test_a_scheme_unstable_at_every_measured_step_is_refused_at_any_step(fmus, tmp_path):
    path = tmp_path / "none.toml"
    path.write_text(f'extends = "{CRANE}"\nreplace = ["limits"]\n[[limits]]\nalgorithm = "jacobi"\nwhen = "payload.k > 5e6"\n'
                    'unstable_down_to = 0.00125\nsource = "a study"\n')
    with pytest.raises(ScenarioError, match=r"unstable at every step measured here, down to 0.00125 s when "
                                            r"payload.k > 5e6 \(measured: a study\); use another algorithm"):
        load_scenario(path, algorithm="jacobi", step=0.0005, settings={"payload.k": 1e7})
    load_scenario(path, algorithm="gauss-seidel", settings={"payload.k": 1e7})
    path.write_text(f'extends = "{CRANE}"\nreplace = ["limits"]\n[[limits]]\nalgorithm = "jacobi"\nmax_step = 0.001\n'
                    'unstable_down_to = 0.001\n')
    with pytest.raises(ScenarioError, match="give max_step .* or unstable_down_to"):
        load_scenario(path)


@pytest.mark.fmu
def test_a_short_study_through_the_fmus_writes_strict_json(fmus, tmp_path):
    study_file = tmp_path / "study.toml"
    study_file.write_text(f'scenario = "{CRANE}"\nhorizon = 2.0\nsteps = [0.01, 0.005]\n'
                          'schemes = [{ algorithm = "gauss-seidel" }, { algorithm = "jacobi" }]\n'
                          '[cases.parked]\n"payload.profile" = 0\n"payload.x_T0" = 6.0\n')
    study = load_study(study_file)
    rows = run_study(study, processes=2)
    assert [r["verdict"] for r in rows] == ["stable"] * 4, rows
    write_report(study, rows, tmp_path / "out")
    report = json.loads((tmp_path / "out" / "stability.json").read_text(),
                        parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert len(report["rows"]) == 4 and (tmp_path / "out" / "energy.png").exists()
    assert "| parked | jacobi p=0 | 10 |" in (tmp_path / "out" / "stability.md").read_text()


def test_the_report_says_when_a_stable_run_s_error_grows_as_a_loss(tmp_path):
    """A loss that deepens faster than linearly is stable, and the study's table says why; so
    is a linear drift that began as a small loss, and the table says that instead."""
    t = np.linspace(0, 200, 2001)
    e = -(0.01 * t + 1e-4 * np.exp(0.03 * t))
    offset = -0.3 + 0.006 * t + 0.02 * np.sin(2 * np.pi * t / 1.7)
    rows = [{"case": case, "scheme": "jacobi p=0", "step": 0.005, **classify(t, error, 200, True), "completed": True,
             "end": 200.0, "error": None, "wall_s": 1.0, "series": [t.tolist(), error.tolist()]}
            for case, error in (("losing", e), ("offset", offset))]
    write_report(load_study(REPOSITORY / "scenarios" / "studies" / "crane-stability.toml"), rows, tmp_path)
    lines = (tmp_path / "stability.md").read_text().splitlines()
    line = next(x for x in lines if x.startswith("| losing"))
    assert "| stable |" in line and "grows as a loss only: no energy created" in line
    line = next(x for x in lines if x.startswith("| offset"))
    assert "| stable |" in line and "the error's rises are even" in line and rows[1]["growth_rate"] > 1e-4


def test_a_bad_study_file_names_the_key_and_value(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('scenario = "nowhere.toml"\nhorizon = -1\nsteps = [0.0]\n')
    with pytest.raises(ScenarioError) as caught:
        load_study(path)
    text = str(caught.value)
    for part in ("scenario = 'nowhere.toml'", "horizon = -1", "steps = [0.0]", "schemes:", "cases ="):
        assert part in text, text


@pytest.mark.fmu
def test_the_crane_refuses_the_schemes_its_study_found_unstable(fmus):
    """scenarios/crane.toml declares docs/stability.md's limits: the default cable runs every
    scheme at 5 ms, every steel rope Gauss–Seidel at 5 ms and Jacobi with held inputs at 5 ms up
    to 1800 kg released from small swings (1500 kg on ropes above 1e7 N/m), heavier payloads and
    larger swings (m_p θ0² against m_T) on ropes above 1e6 N/m at 1.25 ms (heavier payloads above
    3e7 N/m, and above 1500 kg on ropes above 5e7 N/m, at 0.625 ms), the
    unit's own drives there at 1.25 ms (moves above 600 kg, the harmonic force; moves above
    1000 kg on ropes above 3e7 N/m at 0.625 ms), and
    2500 kg or more on more than 5 m of a rope above 3e6 N/m, or the largest swings on ropes
    above 3e7 N/m, at no step; the master's extrapolation (p = 1) no step above 1e6 N/m."""
    for algorithm, p in (("gauss-seidel", 0), ("jacobi", 0), ("jacobi", 1), ("jacobi", 2)):
        load_scenario(CRANE, algorithm=algorithm, extrapolation=p)
    for rope in ({"payload.k": 1e7}, {"payload.k": 1e8}, {"payload.k": 1e8, "payload.m_p": 5000.0}):
        load_scenario(CRANE, settings=rope)
    for rope in ({"payload.k": 3e6}, {"payload.k": 1e7}, {"payload.k": 1e7, "payload.m_p": 1800.0},
                 {"payload.k": 1e8, "payload.m_p": 1500.0},
                 {"payload.k": 1e6, "payload.m_p": 5000.0, "payload.l_p": 5.0}):
        load_scenario(CRANE, algorithm="jacobi", settings={**rope, "payload.profile": 0})
    sweep = {"payload.m_p": 1794.0, "payload.l_p": 2.2, "payload.profile": 0}     # the third sweep's divergence
    for rope, step in ((2.9e7, 0.00125), (8e7, 0.000625)):
        with pytest.raises(ScenarioError, match=f"needs step ≤ {step:g} s here when payload.k > .e7 and payload.m_p > 1500"):
            load_scenario(CRANE, algorithm="jacobi", step=2 * step, settings={**sweep, "payload.k": rope})
        load_scenario(CRANE, algorithm="jacobi", step=step, settings={**sweep, "payload.k": rope})
    load_scenario(CRANE, algorithm="jacobi", settings={"payload.k": 1e8, "payload.m_p": 500.0})     # a light move
    for driven, step in (({"payload.k": 1e7, "payload.m_p": 800.0}, 0.00125),
                         ({"payload.k": 1e8, "payload.m_p": 200.0, "payload.profile": 2}, 0.00125),
                         ({"payload.k": 1e8, "payload.m_p": 1545.0}, 0.000625)):
        with pytest.raises(ScenarioError, match=f"needs step ≤ {step:g} s here when payload.k > .e. and "
                                                ".*payload.profile"):
            load_scenario(CRANE, algorithm="jacobi", step=2 * step, settings=driven)
        load_scenario(CRANE, algorithm="jacobi", step=step, settings=driven)
    for swing in ({"payload.k": 3e6, "payload.m_p": 1800.0, "payload.l_p": 4.27, "payload.theta0": 0.091},
                  {"payload.k": 3e7, "payload.m_p": 1300.0, "payload.l_p": 4.27}):
        with pytest.raises(ScenarioError, match="needs step ≤ 0.00125 s here when payload.k > 1e6 and "):
            load_scenario(CRANE, algorithm="jacobi", settings=swing)
        load_scenario(CRANE, algorithm="jacobi", step=0.00125, settings=swing)
        load_scenario(CRANE, settings=swing)
    with pytest.raises(ScenarioError, match="unstable at every step measured here, down to 0.00125 s when payload.k > 3e7"):
        load_scenario(CRANE, algorithm="jacobi", step=0.00025, settings={"payload.k": 1e8, "payload.m_p": 1282.0,
                                                                        "payload.l_p": 0.5, "payload.theta0": 0.2})
    for heavy in ({"payload.k": 5e6, "payload.m_p": 2500.0, "payload.l_p": 2.0},
                  {"payload.k": 2.5e6, "payload.m_p": 4000.0, "payload.l_p": 6.0}):
        with pytest.raises(ScenarioError, match="needs step ≤ 0.00125 s here when payload.k > 1e6 and payload.m_p > 1800"):
            load_scenario(CRANE, algorithm="jacobi", step=0.0025, settings=heavy)
        load_scenario(CRANE, algorithm="jacobi", step=0.00125, settings=heavy)
    moved = {"payload.k": 7.9e7, "payload.m_p": 2372.0, "payload.l_p": 4.15, "payload.bb_distance": 4.91}
    with pytest.raises(ScenarioError, match="needs step ≤ 0.000625 s here when payload.k > 3e7 and payload.m_p > 1800"):
        load_scenario(CRANE, algorithm="jacobi", step=0.00125, settings=moved)
    load_scenario(CRANE, algorithm="jacobi", step=0.000625, settings=moved)
    with pytest.raises(ScenarioError, match="unstable at every step measured here"):
        load_scenario(CRANE, algorithm="jacobi", step=0.00025, settings={"payload.k": 5e6, "payload.m_p": 5000.0,
                                                                        "payload.l_p": 10.0})
    with pytest.raises(ScenarioError, match="unstable at every step measured here"):
        load_scenario(CRANE, algorithm="jacobi", extrapolation=1, step=0.00125, settings={"payload.k": 3e6})
    load_study(REPOSITORY / "scenarios" / "studies" / "crane-stability.toml")     # the study itself may go beyond


@pytest.mark.fmu
@pytest.mark.parametrize("rope, step", [({"payload.k": 1e7}, 0.005),
                                        ({"payload.k": 1e7, "payload.m_p": 2500.0, "payload.l_p": 10.0}, 0.005),
                                        ({"payload.k": 1e8, "payload.m_p": 200.0, "payload.l_p": 0.5}, 0.005)],
                         ids=["1e7 N/m, 1200 kg on 1 m", "1e7 N/m, 2500 kg on 10 m", "1e8 N/m, 200 kg on 0.5 m"])
def test_a_steel_rope_parked_runs_with_no_growth_and_within_a_joule(fmus, rope, step):
    """Gauss–Seidel at the largest step the crane's limits allow (5 ms up to 1e7 N/m), ζ = 0,
    parked, 300 s: the energy error does not grow faster than linearly (the stability study's
    growth rate) and stays below 1 J (measured over 1000 s: 0.127 J, 0.49 J, 0.0034 J; before the
    re-taken step used the step's mean slope, 1e7 N/m drifted 5.7 J and 2500 kg on 10 m went
    slack at 145 s; before the payload damped the stretching its step does not resolve, 1e8 N/m
    with 200 kg grew at 6e-3 /s)."""
    from cosim_master.studies.validation import Variant
    settings = {"payload.profile": 0, "payload.x_T0": 6.0, **rope}
    load_scenario(CRANE, step=step, settings=settings)                      # allowed by the limits
    row = long_run(CRANE, settings, Variant("gauss-seidel", 0), step, 300.0)
    assert row["verdict"] == "stable" and row["energy_end"] <= 1.0, row["error"] or (row["energy_half"],
                                                                                     row["energy_end"])


@pytest.mark.fmu
@pytest.mark.parametrize("rope, bound", [({"payload.k": 1e7}, 0.5), ({"payload.k": 1e8}, 5.0)],
                         ids=["1e7 N/m", "1e8 N/m"])
def test_jacobi_with_held_inputs_runs_a_steel_rope_at_the_papers_step(fmus, rope, bound):
    """The same FMU files under Jacobi with held inputs (libcosim's and ecos's fixed step),
    1200 kg on 1 m, parked, ζ = 0, 5 ms, 300 s: the frame takes the payload's prediction moved
    onto its girder point at the step's start (next_Ks_*, next_Cs_*), and the energy error does
    not grow (measured 0.132 J and 1.72 J; before that move the same runs diverged at 14.7 s and
    0.05 s). Bounds about 3x what is measured."""
    from cosim_master.studies.validation import Variant
    settings = {"payload.profile": 0, "payload.x_T0": 6.0, **rope}
    load_scenario(CRANE, algorithm="jacobi", settings=settings)              # allowed by the limits
    row = long_run(CRANE, settings, Variant("jacobi", 0), 0.005, 300.0)
    assert row["verdict"] == "stable" and row["energy_end"] <= bound, row["error"] or (row["energy_half"],
                                                                                       row["energy_end"])


@pytest.mark.fmu
def test_a_heavy_payload_on_a_steel_rope_runs_at_the_papers_step(fmus):
    """5000 kg on 10 m of a 1e8 N/m rope, parked, ζ = 0, Gauss–Seidel at 5 ms: the rope couples
    the payload to girder modes of 50-100 Hz (ω Δt 1.6-3.2), which the frame's rho_inf_high
    (0.7 above f_high = 30 Hz) damps. It completes 60 s with no growth (its cable slackens
    and re-tensions in the first 30 s; the balance's largest |e|, 1828 J at 1.37 s, is one
    sample of the snapping cable's strain, and the run keeps no energy it created); with one
    rho_inf for every mode (0.9) the same run diverges (the trolley thrown off the girder at
    32.2 s)."""
    from cosim_master.studies.validation import Variant
    settings = {"payload.profile": 0, "payload.x_T0": 6.0, "payload.k": 1e8, "payload.m_p": 5000.0, "payload.l_p": 10.0}
    load_scenario(CRANE, settings=settings)                                 # allowed by the limits
    row = long_run(CRANE, settings, Variant("gauss-seidel", 0), 0.005, 60.0)
    assert row["verdict"] == "stable", (row["error"], row["energy_half"], row["energy_end"])
    assert abs(row["energy_end"] - row["energy_half"]) < 0.01 * row["energy_end"]
    one = long_run(CRANE, {**settings, "frame.rho_inf_high": 0.9}, Variant("gauss-seidel", 0), 0.005, 60.0)
    assert one["verdict"] == "unstable" and one["error"], one


@pytest.mark.parametrize("command", ["stability", "validate-steps"])
def test_zero_processes_are_refused(command):
    import subprocess
    import sys
    target = (REPOSITORY / "scenarios" / "studies" / "crane-stability.toml") if command == "stability" else CRANE
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", command, str(target), "--processes", "0"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--processes 0: give at least 1" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.fmu
def test_jacobi_with_held_inputs_is_as_good_as_gauss_seidel_for_a_heavy_payload(fmus):
    """2500 kg on 1.5 m, parked, 300 s at 5 ms, ζ = 0 (the issue's case): the frame takes the
    payload's prediction when its values are a step old, so Jacobi with held inputs drifts
    about what Gauss–Seidel does (measured in-process 0.154 and 0.154 J; 0.226 and 0.192 J before
    the outputs took the girder's end values, 3.34 and 3.30 J before the re-taken step used the
    step's mean slope; 64.5 J with the values a step old). The issue's bound:
    10 J, and within twice Gauss–Seidel."""
    from cosim_master.studies.validation import Variant
    heavy = {"payload.profile": 0, "payload.x_T0": 6.0, "payload.m_p": 2500.0, "payload.l_p": 1.5}
    rows = {a: long_run(CRANE, heavy, Variant(a, 0), 0.005, 300.0) for a in ("jacobi", "gauss-seidel")}
    assert all(r["verdict"] == "stable" for r in rows.values()), rows
    assert rows["jacobi"]["energy_end"] <= min(10.0, 2.0 * rows["gauss-seidel"]["energy_end"])


@pytest.mark.fmu
@pytest.mark.parametrize("algorithm, step, case", [
    ("gauss-seidel", 0.005, {"payload.k": 5e7, "payload.m_p": 800.0, "payload.l_p": 2.0, "payload.x_T0": 4.5}),
    ("gauss-seidel", 0.005, {"payload.k": 8e6, "payload.m_p": 3500.0, "payload.l_p": 7.0, "payload.x_T0": 5.5}),
    ("gauss-seidel", 0.005, {"payload.k": 4e6, "payload.m_p": 4000.0, "payload.l_p": 0.8, "payload.x_T0": 8.0}),
    ("gauss-seidel", 0.005, {"payload.k": 1e8, "payload.m_p": 4500.0, "payload.l_p": 1.5, "payload.x_T0": 7.5}),
    ("gauss-seidel", 0.005, {"payload.k": 6e7, "payload.m_p": 3000.0, "payload.l_p": 4.0, "payload.x_T0": 5.0}),
    ("jacobi", 0.005, {"payload.k": 9e5, "payload.m_p": 2000.0, "payload.l_p": 2.0, "payload.x_T0": 7.5}),
    ("jacobi", 0.005, {"payload.k": 5e7, "payload.m_p": 1500.0, "payload.l_p": 3.0, "payload.x_T0": 5.0}),
    ("jacobi", 0.00125, {"payload.k": 1.5e6, "payload.m_p": 3500.0, "payload.l_p": 4.0, "payload.x_T0": 5.5}),
    ("jacobi", 0.00125, {"payload.k": 2e7, "payload.m_p": 3000.0, "payload.l_p": 1.5, "payload.x_T0": 6.5}),
    ("jacobi", 0.000625, {"payload.k": 7.9e7, "payload.m_p": 2372.0, "payload.l_p": 4.15, "payload.profile": 1,
                          "payload.x_T0": 0.0, "payload.bb_distance": 4.91}),
], ids=["GS 5e7 800 kg 2 m", "GS 8e6 3500 kg 7 m", "GS 4e6 4000 kg 0.8 m", "GS 1e8 4500 kg 1.5 m",
        "GS 6e7 3000 kg 4 m", "Jacobi 9e5 2000 kg 2 m at 5 ms", "Jacobi 5e7 1500 kg 3 m at 5 ms",
        "Jacobi 1.5e6 3500 kg 4 m at 1.25 ms", "Jacobi 2e7 3000 kg 1.5 m at 1.25 ms",
        "Jacobi 7.9e7 2372 kg 4.15 m after a move at 0.625 ms"])
def test_the_limits_hold_on_cases_they_were_not_measured_on(fmus, algorithm, step, case):
    """Ropes, masses, lengths and places none of the studies ran, at the largest step the
    crane's [[limits]] allow: the run is accepted, completes 150 s parked (or after a move) with
    ζ = 0 and its energy balance drifts no faster than linearly. The move: a case of the random
    sweep (docs/stability.md) that created 1.2e3 J at 1.25 ms within 80 s."""
    from cosim_master.studies.validation import Variant
    settings = {"payload.profile": 0, **case}
    load_scenario(CRANE, algorithm=algorithm, step=step, settings=settings)       # allowed by the limits
    row = long_run(CRANE, settings, Variant(algorithm, 0), step, 150.0)
    assert row["verdict"] == "stable", (row["error"], row["energy_half"], row["energy_end"])
