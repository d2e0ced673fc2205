"""Sweeps (local processes and a Dask cluster) and the benchmark's smoke run (not its timings:
benchmarks are not timed tests)."""
import json
import os
import subprocess
import sys

import pytest

from cosim_master.studies.sweep import sweep
from conftest import REPOSITORY

pytestmark = pytest.mark.fmu
CRANE = REPOSITORY / "scenarios" / "paper" / "bang-bang-6m.toml"
GRID = {"simulation.stop": [1.5], "payload.m_p": [800.0, 1600.0], "payload.bb_distance": [3.0, 6.0]}


def check(rows, out):
    assert len(rows) == 4 and all(r["completed"] for r in rows)
    heavy = {r["payload.bb_distance"]: r["peak_theta"] for r in rows if r["payload.m_p"] == 1600.0}
    light = {r["payload.bb_distance"]: r["peak_theta"] for r in rows if r["payload.m_p"] == 800.0}
    assert heavy[3.0] != light[3.0]                   # the parameter really reached the FMU
    assert all((out / f"stop=1.5_m_p={m:g}_bb_distance={d:g}" / "results.csv").exists()
               for m in (800, 1600) for d in (3, 6))
    table = (out / "sweep.csv").read_text().splitlines()
    assert table[0].startswith("simulation.stop,payload.m_p,payload.bb_distance,peak_theta") and len(table) == 5


def test_sweep_on_local_processes(fmus, tmp_path):
    check(sweep(CRANE, GRID, tmp_path, processes=2), tmp_path)


def test_sweep_on_a_dask_cluster(fmus, tmp_path):
    distributed = pytest.importorskip("distributed")
    import dask
    with dask.config.set({"temporary-directory": str(tmp_path / "dask")}):     # its scratch space, not /tmp's
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster:
            check(sweep(CRANE, GRID, tmp_path, dask=cluster.scheduler_address), tmp_path)


def test_sweep_with_a_bad_value_fails_before_running(fmus, tmp_path):
    from cosim_master import ScenarioError
    with pytest.raises(ScenarioError, match="m_p"):
        sweep(CRANE, {"payload.m_p": [800.0, "heavy"]}, tmp_path)
    assert not (tmp_path / "sweep.csv").exists()


def test_benchmark_runs_and_reports(fmus, tmp_path):
    scratch = tmp_path / "tmp"                    # its TMPDIR: empty afterwards (ecos leaves its unpacked SSP)
    scratch.mkdir()
    out = subprocess.run([sys.executable, "-m", "gantry_cosim.cli", "bench", "--quick", "--stop", "0.5",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=600,
                         env={**os.environ, "TMPDIR": str(scratch)})
    assert out.returncode == 0, out.stderr
    assert not list(scratch.iterdir()), list(scratch.iterdir())
    report = json.loads((tmp_path / "bench.json").read_text())
    for case in ("master_gauss_seidel", "master_python_gauss_seidel", "raw_gauss_seidel", "master_jacobi",
                 "master_steel_rope", "master_heavy_swing", "direct_numpy"):
        assert report["cases"][case]["steps"] == 100 and report["cases"][case]["stepping_s"] > 0
    assert report["derived"]["master_over_physics"] > 0 and report["meshes"][0]["elements"] == 56
    assert report["memory"][0]["steps"] == 100
    text = (tmp_path / "bench.md").read_text()
    assert "| elements |" in text and "| measure | target | measured |" in text and "a steel rope" in text
    assert "5000 kg on 0.5 m" in text
    assert (tmp_path / "bench.png").stat().st_size > 10_000
