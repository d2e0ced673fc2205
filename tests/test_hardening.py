"""Hostile or unlucky input: names that would write outside the chosen folder, inputs that would
not end, and numbers that would be silently wrong are refused with the key and the value, or
give the right result (tests write only into temporary folders)."""
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim_master import ScenarioError, load_scenario, parse_scenario
from cosim_master.scenario.expressions import parse_expression
from gantry_cosim.cli import main
from gantry_cosim.options import SCENARIOS

TWO_MASS = SCENARIOS / "two-mass.toml"


def _with(tmp_path, text, name="case.toml"):
    """A scenario file that extends two-mass.toml with ``text``."""
    path = tmp_path / name
    path.write_text(f'extends = "{TWO_MASS}"\n{text}', encoding="utf-8")
    return path


@pytest.mark.parametrize("text, message", [
    ('name = "../../escaped"', "name = '../../escaped': a scenario's name is its results folder's name"),
    ('name = "/tmp/abs"', "name = '/tmp/abs'"),
    ('[[figures]]\nfile = "/abs/x.png"\nseries = [{ y = "left.x" }]', "figures[0].file = '/abs/x.png'"),
    ('[[figures]]\nfile = "../../x.png"\nseries = [{ y = "left.x" }]', "figures[0].file = '../../x.png'"),
    ('[[figures]]\nfile = "results.csv"\nseries = [{ y = "left.x" }]', "figures[0].file = 'results.csv'"),
    ('[simulation.adaptive]\nsafety = 1.5', "simulation.adaptive.safety = 1.5: must be in (0, 1]"),
    ('[[derived]]\nname = "r"\nexpression = "sqrt(abs(left.x), left.v)"', "sqrt() takes 1 argument, got 2"),
    ('[[derived]]\nname = "r"\nexpression = "initial()"', "initial() takes 1 argument, got 0"),
    ('[simulation]\nstart = 1e17\nstop = 1.00000000000001e17\nstep = 4.0', "advances no time"),
    ('[variants.other]\nparameters = {}\n[[derived]]\nname = "dx"\nexpression = "left.x - other:left.x"\n'
     '[[figures]]\nfile = "dx.png"\nseries = [{ y = "dx", run = "other" }]',    # plotted the base's dx as other's
     "figures[0].series[0].run = 'other': 'dx' is a derived column, of no one run"),
])
def test_a_bad_value_is_refused_before_anything_runs_naming_key_and_value(fmus, tmp_path, text, message):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(_with(tmp_path, text))
    assert message in str(caught.value), str(caught.value)


def test_extends_reads_only_regular_files(fmus, tmp_path):
    path = tmp_path / "zero.toml"
    path.write_text('extends = "/dev/zero"\n', encoding="utf-8")
    started = time.perf_counter()
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_scenario(path)
    assert time.perf_counter() - started < 5


def test_an_expression_ends_at_once_and_numbers_are_floats():
    expression = parse_expression("a.x + 9**9**9", {"a.x"})
    started = time.perf_counter()
    assert np.all(np.isinf(expression.evaluate(lambda c: np.arange(3.0))))
    assert time.perf_counter() - started < 1


def test_initial_is_the_run_s_first_row_in_every_block(fmus, tmp_path):
    """A run of 10001 rows (more than the 8192 read at a time): derived ``x - initial(x)`` is
    x - x(0) on every row, and so is a metric's."""
    path = _with(tmp_path, '[simulation]\nstop = 20.0\nstep = 0.002\n[[derived]]\nname = "dx"\n'
                           'expression = "left.x - initial(left.x)"\n[[metrics]]\nname = "last"\n'
                           'expression = "left.x - initial(left.x)"\nreduce = "final"\n')
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plots"]) == 0
    from cosim_master import read_csv
    results, derived = read_csv(out / "results.csv"), read_csv(out / "derived.csv")
    assert len(results) == 10001 > 8192
    assert np.array_equal(derived["dx"], results["left.x"] - results["left.x"][0])
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"]["base"]["last"] == pytest.approx(results["left.x"][-1] - results["left.x"][0], abs=0)


def test_export_refuses_an_existing_file_and_names_fmus_by_a_safe_name(fmus, tmp_path, capsys):
    """An FMU whose modelName is a path ("../../../evil") is exported under an identifier, inside
    the archive and the OSP folder; an existing SSP is replaced only with --overwrite."""
    evil = tmp_path / "evil.fmu"
    with zipfile.ZipFile(fmus["MassSpringDamper"]) as source, zipfile.ZipFile(evil, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelName="MassSpringDamper"', b'modelName="../../../evil"')
            target.writestr(item, data)
    scenario = tmp_path / "evil.toml"
    scenario.write_text(f'[simulation]\nstop = 0.1\nstep = 0.01\n[fmus.cart]\npath = "{evil}"\n', encoding="utf-8")
    ssp, osp = tmp_path / "out" / "a.ssp", tmp_path / "out" / "osp"
    assert main(["export", str(scenario), "--ssp", str(ssp), "--osp", str(osp)]) == 0
    names = zipfile.ZipFile(ssp).namelist()
    assert all(".." not in n for n in names) and "resources/_________evil.fmu" in names, names
    assert (osp / "_________evil.fmu").exists() and not list(tmp_path.parent.glob("evil*.fmu"))
    capsys.readouterr()
    assert main(["export", str(scenario), "--ssp", str(ssp)]) == 2
    assert "exists; choose another name or pass --overwrite" in capsys.readouterr().err
    assert main(["export", str(scenario), "--ssp", str(ssp), "--overwrite"]) == 0


def test_sweep_labels_stay_apart(fmus, tmp_path):
    """1 and 1.0000001 print alike with %g: each combination still gets its own folder."""
    out = tmp_path / "sweep"
    assert main(["sweep", str(TWO_MASS), "--set", "left.M=1,1.0000001", "--out", str(out)]) == 0
    folders = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert folders == ["M=1", "M=1.0000001"], folders


def test_overwrite_removes_only_what_this_tool_wrote(fmus, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(TWO_MASS), "--out", str(out), "--quiet"]) == 0
    (out / "notes.md").write_text("my own notes", encoding="utf-8")
    (out / "data.csv").write_text("1,2\n", encoding="utf-8")
    ours = {p.name for p in out.iterdir()} - {"notes.md", "data.csv"}
    assert main(["run", str(TWO_MASS), "--out", str(out), "--quiet", "--overwrite", "--no-plots"]) == 0
    assert (out / "notes.md").read_text() == "my own notes" and (out / "data.csv").exists()
    assert not (out / "recorded.png").exists()          # the earlier run's plot went with --overwrite
    assert "results.csv" in ours and (out / "results.csv").exists()


def test_two_scenarios_with_one_name_are_refused_before_either_runs(fmus, tmp_path, capsys):
    copy = tmp_path / "copy.toml"
    copy.write_text(TWO_MASS.read_text(encoding="utf-8").replace('"../build/', f'"{TWO_MASS.parent}/../build/'),
                    encoding="utf-8")
    assert main(["run", str(TWO_MASS), str(copy), "--out", str(tmp_path / "both"), "--quiet"]) == 2
    assert "are both named 'two-mass'" in capsys.readouterr().err
    assert not (tmp_path / "both").exists()


def _children(pid):
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.parametrize("signum", ["SIGTERM", "SIGINT"])
def test_a_signal_stops_a_sweep_its_workers_and_keeps_the_finished_runs(fmus, tmp_path, signum):
    """SIGTERM (or Ctrl-C, sent to the parent alone) while two workers run long jobs: the command
    ends within seconds with rc 130, its workers are gone, their unpacked FMUs removed, and the
    sweep's table says which runs did not finish, also when the command starts with SIGINT
    ignored (as a shell starts a background job), as a single run does."""
    import contextlib
    import os
    import signal
    import subprocess
    import sys
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "gantry_cosim.cli", "sweep", str(TWO_MASS), "--set",
               "simulation.stop=20000", "--set", "left.M=1,2,3,4", "--out", str(out)]
    process = subprocess.Popen(command, env={**os.environ, "TMPDIR": str(temporary), "PYTHONFAULTHANDLER": "1"},
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 60
    workers = []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.5)
        workers = [c for c in _children(process.pid) if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text()]
    time.sleep(3)                                        # the workers are inside their runs
    sent = time.monotonic()
    process.send_signal(getattr(signal, signum))
    try:
        _, err = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:                    # where it hangs: every thread's stack
        process.send_signal(signal.SIGABRT)
        time.sleep(2)
        for worker in workers:                            # they hold the pipes open
            with contextlib.suppress(ProcessLookupError):
                os.kill(worker, signal.SIGKILL)
        _, err = process.communicate(timeout=10)
        pytest.fail(f"not stopped within 30 s of {signum}; its threads then:\n{err}")
    assert process.returncode == 130 and time.monotonic() - sent < 10, err
    assert len(workers) == 2
    time.sleep(0.5)
    for worker in workers:
        with pytest.raises(ProcessLookupError):
            os.kill(worker, 0)
    assert not [p for p in temporary.iterdir() if p.is_dir()], list(temporary.iterdir())
    table = (out / "sweep.md").read_text()
    assert table.count("interrupted before it finished") + table.count("interrupted by the user") >= 2, table
    assert "Interrupted" in (out / "report.html").read_text()


def _limited(limit):
    import resource

    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_a_file_size_limit_ends_the_run_with_whole_rows_and_a_summary(fmus, tmp_path):
    """A 300 kB file-size limit (ulimit -f) meets the CSV mid-run: rc 1, one message naming the
    file and the limit, every line of the CSV with the header's field count, summary.json
    "completed": false with the reason. Without --force the run is refused before it starts."""
    import json
    import subprocess
    import sys
    out = tmp_path / "run"
    command = [sys.executable, "-m", "gantry_cosim.cli", "run", str(TWO_MASS), "--set", "simulation.stop=200",
               "--out", str(out), "--quiet", "--no-plots"]
    refused = subprocess.run(command, capture_output=True, text=True, preexec_fn=_limited(300_000), timeout=120)
    assert refused.returncode == 2 and "more than the file-size limit" in refused.stderr, refused.stderr
    done = subprocess.run(command + ["--force", "--overwrite"], capture_output=True, text=True,
                          preexec_fn=_limited(300_000), timeout=120)
    assert done.returncode == 1, done.stderr
    assert "file too large for the process's file-size limit (300000 bytes" in done.stdout + done.stderr
    csv = out / "results.incomplete.csv"
    lines = csv.read_text().splitlines()
    fields = lines[0].count(",")
    assert len(lines) > 100 and all(line.count(",") == fields and not line.endswith(",") for line in lines)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and "file too large" in summary["runs"]["base"]["error"]


def test_a_full_disk_is_named_with_its_free_space(tmp_path):
    import errno

    from cosim_master.results.recording import space_problem
    text = space_problem(tmp_path / "results.csv", OSError(errno.ENOSPC, "No space left on device"))
    assert text.startswith("no space left on its file system (") and text.endswith(" bytes free)")


def test_two_instances_of_one_name_keep_their_own_fmu_messages(fmus):
    """Runs in two threads name their instances alike ("payload"): FMU messages are routed by the
    FMU instance name, so each instance gets a name of its own and keeps its own messages."""
    from cosim_master import SlaveError
    from cosim_master.fmi.fmi2_slave import FmuSlave, Refs
    first, second = FmuSlave(fmus["MassSpringDamper"], "payload"), FmuSlave(fmus["MassSpringDamper"], "payload")
    try:
        assert first.instance_name != second.instance_name
        with pytest.raises(SlaveError) as caught:
            first.set_real(Refs([99999]), [1.0])
        assert "99999" in str(caught.value)
        assert not any("99999" in m for _, m in second.messages)
    finally:
        first.close(), second.close()
