"""Reliability: arbitrary scenario input never gives a traceback, interrupts and failures keep
partial results, FMU instances come and go without leaking, long sequences repeat exactly."""
import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim_master import ScenarioError, load_scenario, parse_scenario, run_scenario
from cosim_master.fmi.fmi2_slave import FmuSlave
from conftest import REPOSITORY

pytestmark = pytest.mark.fmu
TWO_MASS = REPOSITORY / "scenarios" / "two-mass.toml"

scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.booleans())
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                        st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=8)


def base_raw():
    raw = tomllib.loads(TWO_MASS.read_text())
    for spec in raw["fmus"].values():
        spec["path"] = str((TWO_MASS.parent / spec["path"]).resolve())
    return raw


def mutate(raw, path, value):
    node = raw
    for key in path[:-1]:
        node = node[key] if isinstance(node, dict) else node[int(key) % len(node)]
    if isinstance(node, dict):
        node[path[-1]] = value
    elif isinstance(node, list) and node:
        node[int(path[-1]) % len(node)] = value


def paths(node, prefix=()):
    """Every key path of a parsed TOML document."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,)
            yield from paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (str(i),)
            yield from paths(v, prefix + (str(i),))


ALL_PATHS = None


@settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", 150)), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_mutation_of_a_scenario_is_accepted_or_refused_cleanly(fmus, data):
    """Property: parsing never raises anything but ScenarioError, whose problems name a key."""
    global ALL_PATHS
    raw = base_raw()
    ALL_PATHS = ALL_PATHS or sorted(set(paths(raw)))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(ALL_PATHS + [("simulation", "extra"), ("bogus",)]))
        try:
            mutate(raw, path, data.draw(values))
        except (KeyError, IndexError, TypeError, ValueError, ZeroDivisionError):
            pass                                     # the path vanished under an earlier mutation
    try:
        scenario = parse_scenario(raw, TWO_MASS)
    except ScenarioError as error:
        assert error.problems and all(isinstance(p, str) and p for p in error.problems)
        assert str(TWO_MASS) in str(error)
    else:
        assert scenario.simulation.step > 0 and scenario.simulation.stop > scenario.simulation.start


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=300))
def test_any_file_content_is_refused_cleanly(fmus, tmp_path_factory, text):
    path = tmp_path_factory.mktemp("s") / "scenario.toml"
    path.write_text(text)
    try:
        load_scenario(path)
    except ScenarioError as error:
        assert str(path) in str(error)


def _rss_mb():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024.0


CYCLES = """
import gc, os, sys
from cosim_master.fmi.fmi2_slave import FmuSlave
def rss_kb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024
def cycle(i):
    slave = FmuSlave(sys.argv[1], f"cycle{i}")
    slave.setup(0.0, 1.0)
    slave.enter_initialization(0.0)
    slave.exit_initialization(0.0)
    slave.do_step(0.0, 0.005)
    slave.close()
warm, count = int(sys.argv[2]), int(sys.argv[3])
for i in range(warm):                 # warm-up: imports, caches, allocator arenas
    cycle(i)
gc.collect()
before = rss_kb()
for i in range(warm, warm + count):
    cycle(i)
gc.collect()
print((rss_kb() - before) / count)
"""


def _growth_per_cycle_kb(path, warm=200, count=1000):
    out = subprocess.run([sys.executable, "-c", CYCLES, str(path), str(warm), str(count)], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return float(out.stdout.split()[-1])


# pythonfmu 0.7.0's wrapper itself keeps 1.2-2.0 KB per instance (the MRO and reprs it
# inspects, a sys.path string; measured with tracemalloc: all of it allocated inside
# fmi2Instantiate by the wrapper, none by the slave); before the entry-module fix it was 17-71
# KB. The FMI binding class adds one class to that MRO (about +0.3 KB). 2.5 KB per cycle over
# 1000 cycles is the bound; RSS moves in pages, so 1000 cycles resolve it to 4 B.
@pytest.mark.parametrize("name", ["FlexibleFrame", "TrolleyPayload"])
def test_a_pythonfmu_build_instantiated_and_freed_1000_times_grows_at_most_2_5_kb_per_cycle(python_fmus, name):
    assert _growth_per_cycle_kb(python_fmus[name]) <= 2.5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["MassSpringDamper", "Pendulum"])
def test_every_fmu_instantiates_and_frees_1000_times_within_2_5_kb_per_cycle(python_fmus, name):
    assert _growth_per_cycle_kb(python_fmus[name]) <= 2.5


def test_the_fmu_module_keeps_its_references_balanced_across_instances(python_fmus):
    """pythonfmu 0.7.0 drops a reference to the entry module's dict per instance that it never
    took; the entry module holds one per run to balance it (gantry_cosim/fmu_builder.py). Unbalanced,
    the count drifts by one per instance and the dict is freed while in use (heap corruption;
    seen as 'corrupted double-linked list' at exit)."""
    counts = []
    for i in range(6):
        FmuSlave(python_fmus["MassSpringDamper"], f"balance{i}").close()
        counts.append(sys.getrefcount(sys.modules["MassSpringDamper"].__dict__))
    assert len(set(counts)) == 1, counts


def test_ctrl_c_keeps_partial_results_marked_incomplete(fmus, tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--step", "0.0001",
                             "--set", "simulation.stop=200", "--out", str(out), "--no-plots", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and "runs base" not in (proc.stdout.readline() or ""):
        pass
    time.sleep(2.0)                                   # well into the stepping
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stdout + stderr
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["completed"] and "interrupted by the user" in summary["runs"]["base"]["error"]
    assert (out / "results.incomplete.csv").exists() and not (out / "results.csv").exists()
    rows = (out / "results.incomplete.csv").read_text().splitlines()
    assert 10 < len(rows) < 2_000_000
    assert not list(out.glob("*.tmp"))


def test_existing_results_are_not_overwritten(fmus, tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--out", str(out), "--no-plots", "--quiet"]
    assert subprocess.run(args, capture_output=True).returncode == 0
    first = (out / "results.csv").read_bytes()
    again = subprocess.run(args, capture_output=True, text=True)
    assert again.returncode == 2 and "already holds results" in again.stderr
    assert (out / "results.csv").read_bytes() == first


def test_cli_names_file_key_and_value_of_a_bad_override(fmus, tmp_path):
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--set",
                          "left.M=-3", "--no-plots"], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 1 or out.returncode == 2
    text = out.stdout + out.stderr
    assert "M = -3" in text and "left" in text and "Traceback" not in text


@pytest.mark.slow
def test_soak_100_runs_in_one_process_repeat_exactly_without_growth(fmus):
    """Soak (make test-slow): 100 consecutive runs of the verification system in one process."""
    scenario = load_scenario(REPOSITORY / "scenarios" / "paper" / "msd-pendulum.toml")
    first = run_scenario(scenario)["base"].data
    for _ in range(9):
        run_scenario(scenario)
    before = _rss_mb()
    for _ in range(90):
        data = run_scenario(scenario)["base"].data
        assert np.array_equal(data.view(np.float64), first.view(np.float64))
    assert _rss_mb() - before < 20


CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-12m.toml"


@pytest.mark.parametrize("setting", ["payload.m_p=-800", "payload.l_p=0"])
def test_a_crane_run_that_fails_at_t0_ends_cleanly_with_its_summary(fmus, tmp_path, setting):
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "run", str(CRANE), "--set", setting,
                          "--set", "simulation.stop=0.1", "--out", str(tmp_path / "r"), "--no-plots"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1 and "Traceback" not in out.stderr + out.stdout, out.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["completed"] is False
    assert setting.split(".")[1].split("=")[0] in json.dumps(summary["runs"])     # the error names the value


def test_an_unwritable_output_folder_is_refused_before_anything_runs(fmus, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--out",
                          str(blocker / "results")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert f"cannot write results to {blocker / 'results'}: Not a directory" in out.stderr


def _cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "gantry_cosim.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def test_a_killed_run_keeps_its_rows_and_a_summary_saying_it_did_not_end(fmus, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--step", "0.0001",
                             "--set", "simulation.stop=200", "--out", str(out), "--no-plots", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(tmp_path)})    # SIGKILL leaves its unpacked FMU there
    partial = out / "results.incomplete.csv"
    deadline = time.time() + 60
    while time.time() < deadline and not (partial.exists() and partial.stat().st_size > 100_000):
        time.sleep(0.2)
    time.sleep(1.5)                                   # rows are synced at least once a second
    proc.kill()
    proc.communicate(timeout=60)
    rows = partial.read_text().splitlines()
    assert len(rows) > 1000 and rows[0].startswith("time [s],")
    last = [float(v) for v in rows[-2].split(",")]     # the last line may be cut mid-write
    assert last[0] > 0.1 and all(np.isfinite(last))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and "has not ended" in summary["error"]
    assert not (out / "results.csv").exists()
    # the folder's lock died with the process: a new run may take the folder over
    again = _cli("run", TWO_MASS, "--out", out, "--overwrite", "--no-plots", "--quiet")
    assert again.returncode == 0, again.stderr
    assert (out / "results.csv").exists() and not partial.exists()


def test_an_interrupt_while_the_results_are_written_still_leaves_a_true_summary(fmus, tmp_path, monkeypatch):
    """SIGTERM after the runs ended, while derived.csv is written (the CLI's SIGTERM is Ctrl-C):
    the writing ends, the plots are skipped and the summary says the runs completed and what was
    not drawn; then the interrupt goes on. Before, it stopped the writing with the provisional
    summary left, which sent the user to *.incomplete.csv files that did not exist, beside a
    partial derived.csv.tmp."""
    from cosim_master.results import folder as results_folder
    from cosim_master.interrupts import raise_interrupt
    scenario = load_scenario(CRANE, stop=0.5)
    results = run_scenario(scenario)
    out = tmp_path / "out"
    out.mkdir()
    results_folder.begin_results(scenario, out)
    add, rows = results_folder.Thinned.add, []

    def add_and_interrupt(self, row):
        rows.append(row)
        if len(rows) == 20:
            os.kill(os.getpid(), signal.SIGTERM)
        add(self, row)
    monkeypatch.setattr(results_folder.Thinned, "add", add_and_interrupt)
    previous = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        with pytest.raises(KeyboardInterrupt):
            results_folder.write_results(scenario, results, out)
    finally:
        signal.signal(signal.SIGTERM, previous)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and "error" not in summary
    assert summary["failed_writes"] == [f"{out}: the plots, not drawn (interrupted by the user)"]
    assert summary["figures"] == [] and not list(out.glob("*.png")) and not list(out.glob("*.tmp"))
    derived = (out / "derived.csv").read_text().splitlines()
    assert len(derived) == len(results["base"].data) + 1 == len(rows) + 1
    assert {"results.csv", "results-rigid.csv", "derived.csv", "summary.json"} <= set(summary["files"])


PEAK_RSS = """
import resource, sys
from gantry_cosim.cli import main
status = main(sys.argv[1:])
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
sys.exit(status)
"""


def test_peak_memory_of_a_run_streaming_to_disk_does_not_grow_with_its_length(fmus, tmp_path):
    peaks = {}
    for stop in (20, 400):                            # 1e4 and 2e5 steps
        out = subprocess.run([sys.executable, "-c", PEAK_RSS, "run", str(TWO_MASS), "--set",
                              f"simulation.stop={stop}", "--out", str(tmp_path / str(stop)), "--quiet"],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        peaks[stop] = int(out.stdout.split()[-1])
    # 1.9e5 more rows held in memory would be 1.9e5 x 5 columns x 8 B = 7.6 MB at the least; the
    # thinned plot copy is capped at 32768 rows (1.3 MB), reached by both runs' plots
    assert peaks[400] <= 1.10 * peaks[20], peaks


def test_absurd_step_counts_are_refused_before_anything_loads(fmus, tmp_path):
    for setting in (["--step", "1e-300"], ["--set", "simulation.stop=1e9"]):
        out = _cli("run", TWO_MASS, *setting, "--out", tmp_path / "x", "--quiet")
        assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
        assert "more than the 1e+09 a run may take" in out.stderr
        summary = json.loads((tmp_path / "x" / "summary.json").read_text())     # --out: the refusal is kept
        assert summary["completed"] is False and "1e+09" in summary["error"]
        assert [p.name for p in (tmp_path / "x").iterdir() if p.name != ".cosim-written"] == ["summary.json"]
        (tmp_path / "x" / "summary.json").unlink()


def test_an_extending_scenario_appends_connections_unless_it_replaces_them(fmus, tmp_path):
    extra = ('\n[[connections]]\nfrom = "left.x"\nto = "right.x_c"\n')
    appended = tmp_path / "appended.toml"                # the inherited four are kept: a fifth
    appended.write_text(f'extends = "{TWO_MASS}"' + extra)  # into the same input is a conflict
    with pytest.raises(ScenarioError, match=r"connections\[4\].to = 'right.x_c': already driven by connections\[0\]"):
        load_scenario(appended)
    replaced = tmp_path / "replaced.toml"
    replaced.write_text(f'extends = "{TWO_MASS}"\nreplace = ["connections"]' + extra)
    assert [c.target for c in load_scenario(replaced).connections] == [("right", "x_c")]
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(f'extends = "{TWO_MASS}"\nreplace = ["fmus"]\n')
    with pytest.raises(ScenarioError, match="replace = \\['fmus'\\]: expected a list of connections"):
        load_scenario(wrong)


def test_a_connection_between_incompatible_units_is_refused(fmus, tmp_path):
    bad = tmp_path / "units.toml"                     # a velocity into a force
    bad.write_text(f'extends = "{TWO_MASS}"\n[[connections]]\nfrom = "right.v"\nto = "left.F_ext"\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(bad)
    problems = caught.value.problems
    assert problems == ["connections[4]: right.v -> left.F_ext: incompatible units: 'm/s' -> 'N'"]


def test_same_unit_under_two_names_is_accepted_and_a_scale_factor_refused():
    from cosim_master.fmi.interface import FmuInterface, unit_mismatch

    def model(unit, kg=0, m=0, s=0, factor=1.0):
        base = type("Base", (), dict(kg=kg, m=m, s=s, A=0, K=0, mol=0, cd=0, rad=0, factor=factor, offset=0.0))
        variable = type("V", (), dict(name="v", unit=unit, declaredType=None, type="Real", causality="input",
                                      variability="continuous", valueReference=0, start=None, description=""))
        return FmuInterface(type("M", (), dict(fmiVersion="2.0", modelVariables=[variable], outputs=[],
                                               unitDefinitions=[type("U", (), dict(name=unit, baseUnit=base))])))
    assert unit_mismatch(model("N", kg=1, m=1, s=-2), "v", model("kg.m/s2", kg=1, m=1, s=-2), "v") is None
    assert "different scales" in unit_mismatch(model("mm", m=1, factor=1e-3), "v", model("m", m=1), "v")
    assert unit_mismatch(model(""), "v", model("m", m=1), "v") is None


@pytest.mark.parametrize("build, damage, message", [
    ("python", "module", "is a pythonfmu FMU whose module resources/MassSpringDamper.py is missing"),
    ("python", "binary", "has no binary for this platform (linux64; it has win64): rebuild it for linux64"),
    ("python", "import", "RuntimeError('broken on purpose')"),
    ("native", "binary", "has no binary for this platform (linux64; it has none): compile one from the C sources")])
def test_a_broken_fmu_ends_the_run_with_its_reason_not_a_crash(fmus, python_fmus, tmp_path, build, damage, message):
    import zipfile
    broken = tmp_path / "broken.fmu"
    original = (python_fmus if build == "python" else fmus)["MassSpringDamper"]
    with zipfile.ZipFile(original) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if damage == "module" and item.filename == "resources/MassSpringDamper.py":
                continue
            if damage == "binary" and item.filename.startswith("binaries/linux64/"):
                continue
            if damage == "import" and item.filename == "resources/mass_spring_damper.py":
                data += b"\nraise RuntimeError('broken on purpose')\n"
            target.writestr(item, data)
    scenario = tmp_path / "broken.toml"
    scenario.write_text(TWO_MASS.read_text().replace('"../build/fmus/MassSpringDamper.fmu"', f'"{broken}"', 1)
                        .replace("../build/fmus/", str(fmus["MassSpringDamper"].parent) + "/"))
    out = _cli("run", scenario, "--out", tmp_path / "r", "--no-plots", "--quiet")
    assert out.returncode == 1 and "Traceback" not in out.stdout + out.stderr, out.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["completed"] is False and message in summary["runs"]["base"]["error"]


def test_studies_follow_the_folder_rule_of_run(fmus, tmp_path):
    out = tmp_path / "sweep"
    first = _cli("sweep", TWO_MASS, "--set", "left.k=10,20", "--out", out, "--processes", "1")
    assert first.returncode == 0, first.stderr
    again = _cli("sweep", TWO_MASS, "--set", "left.k=10,20", "--out", out, "--processes", "1")
    assert again.returncode == 2 and "already holds results" in again.stderr
    replaced = _cli("sweep", TWO_MASS, "--set", "left.k=30", "--out", out, "--processes", "1", "--overwrite")
    assert replaced.returncode == 0, replaced.stderr
    assert "k=30" in (out / "sweep.csv").read_text() and "k=10" not in (out / "sweep.csv").read_text()
    busy = tmp_path / "busy"
    with __import__("cosim_master").output_folder("x", busy):
        taken = _cli("validate-steps", TWO_MASS, "--out", busy, "--overwrite", "--steps", "0.004,0.002,0.001")
    assert taken.returncode == 2 and "in use by another run" in taken.stderr


def test_a_bug_reaches_the_user_as_one_line_and_rc_3(fmus, tmp_path, monkeypatch, capsys):
    """An unexpected exception anywhere in a command (here: writing the results) is reported in
    one line naming the command and the exception, no traceback; GANTRY_COSIM_DEBUG=1 shows it."""
    import cosim_master
    from gantry_cosim import cli

    def broken(*args, **kwargs):
        raise RuntimeError("a bug on purpose")
    monkeypatch.setattr(cosim_master, "write_results", broken)
    monkeypatch.delenv("GANTRY_COSIM_DEBUG", raising=False)
    status = cli.main(["run", str(TWO_MASS), "--out", str(tmp_path / "r"), "--quiet", "--no-plots"])
    err = capsys.readouterr().err
    assert status == 3 and "gantry-cosim run failed unexpectedly: RuntimeError: a bug on purpose" in err
    assert "Traceback" not in err
    assert (tmp_path / "r" / "results.csv").exists()        # the rows were on disk before the bug
