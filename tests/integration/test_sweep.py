"""Parameter sweeps on dask.distributed: the points, a real scheduler with two worker processes
over TCP, failed points recorded, a rerun skipping what is done on the same whole scene and
running the rest."""

import csv
import json
import subprocess
import sys
import time

import pytest

from ancf_core.studies.sweep import run_point, run_sweep, split_values, sweep_points

SHORT = ["solver.t_end=0.05", "beam.elements=2", "beam.element=cable", "outputs.ry_norm_at=[]"]


def test_points_are_the_cross_product_the_zip_or_samples():
    vary = {"material.E": ["1e6", "2e6"], "gravity.g": ["9.81", "20", "50"]}
    assert len(sweep_points(vary)) == 6
    assert sweep_points(vary)[1] == {"material.E": "1e6", "gravity.g": "20"}
    assert sweep_points({"a": ["1", "2"], "b": ["3", "4"]}, zipped=True) == [
        {"a": "1", "b": "3"}, {"a": "2", "b": "4"}]
    with pytest.raises(ValueError, match="differ in length"):
        sweep_points(vary, zipped=True)
    drawn = sweep_points(samples=50, ranges={"material.E": "1e5:1e7:log", "gravity.g": "0:10"},
                         seed=3)
    E = [float(p["material.E"]) for p in drawn]
    assert len(drawn) == 50 and 1e5 <= min(E) and max(E) <= 1e7
    assert drawn == sweep_points(samples=50, ranges={"material.E": "1e5:1e7:log",
                                                     "gravity.g": "0:10"}, seed=3)
    with pytest.raises(ValueError, match="material.E"):
        sweep_points(samples=2, ranges={"material.E": "5:1"})
    assert split_values("[0, -5],[0, -9]") == ["[0, -5]", "[0, -9]"]


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two workers as separate processes, talking TCP on this machine."""
    file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    for _ in range(300):
        if file.exists() and file.read_text().strip():
            break
        time.sleep(0.1)
    address = json.loads(file.read_text())["address"]
    assert address.startswith("tcp://")
    procs += [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                "--nthreads", "1", "--no-dashboard"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
              for _ in range(2)]
    yield address
    for p in procs:
        p.terminate()
    for p in procs:
        p.wait(timeout=30)


def test_a_sweep_runs_on_a_scheduler_records_failures_and_skips_what_is_done(tmp_path,
                                                                              cluster):
    points = sweep_points({"material.E": ["7e5", "2e6"], "material.nu": ["0.3", "0.7"]})
    rows = run_sweep(None, points, tmp_path / "out", overrides=SHORT, scheduler=cluster,
                     progress=False)
    status = {(r["material.E"], r["material.nu"]): r["status"] for r in rows}
    assert status == {("7e5", "0.3"): "ok", ("2e6", "0.3"): "ok", ("7e5", "0.7"): "invalid",
                      ("2e6", "0.7"): "invalid"}
    bad = next(r for r in rows if r["status"] == "invalid")
    assert "material.nu = 0.7" in bad["reason"]
    with open(tmp_path / "out" / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["id"] for r in table] == ["p0000", "p0001", "p0002", "p0003"]
    ok = [r for r in table if r["status"] == "ok"]
    assert all((tmp_path / "out" / r["folder"] / "results.csv").exists() for r in ok)
    assert float(ok[0]["tip_y"]) != float(ok[1]["tip_y"])  # E changed the motion
    stamp = (tmp_path / "out" / "points" / "p0000" / "summary.json").stat().st_mtime_ns
    again = run_sweep(None, points, tmp_path / "out", overrides=SHORT, scheduler=cluster,
                      progress=False)
    assert again == rows
    assert (tmp_path / "out" / "points" / "p0000" / "summary.json").stat().st_mtime_ns == stamp


def test_a_sweep_runs_the_locking_free_element(tmp_path, cluster):
    """The sweep machinery is element-blind: two values of E on 2 shear_locking_free elements."""
    overrides = [*SHORT, "beam.element=shear_locking_free"]
    rows = run_sweep(None, sweep_points({"material.E": ["7e5", "2e6"]}), tmp_path / "out",
                     overrides=overrides, scheduler=cluster, progress=False)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert float(rows[0]["tip_y"]) != float(rows[1]["tip_y"])  # E changed the motion


def test_a_changed_base_scene_recomputes_and_a_failed_point_is_run_again(tmp_path, cluster,
                                                                        monkeypatch):
    """A stored point is reused only when it was ok on the same whole scene: another
    ``solver.t_end`` in the fixed settings (not a varied key) recomputes every point, and a
    point whose earlier run failed is run again rather than its failure kept."""
    import ancf_core.run.simulation

    points = sweep_points({"material.E": ["7e5", "2e6"]})
    out = tmp_path / "out"
    rows = run_sweep(None, points, out, overrides=SHORT, scheduler=cluster, progress=False)
    assert [float(r["t_reached"]) for r in rows] == [0.05, 0.05]
    shorter = [*SHORT, "solver.t_end=0.04"]
    rows = run_sweep(None, points, out, overrides=shorter, scheduler=cluster, progress=False)
    assert [(r["status"], float(r["t_reached"])) for r in rows] == [("ok", 0.04), ("ok", 0.04)]
    # p0001 failed in an earlier run of the same scene (here: in this process, where the
    # simulation raises; the workers are other processes and run it normally)
    def broken(*args, **kwargs):
        raise RuntimeError("the worker ran out of memory")

    monkeypatch.setattr(ancf_core.run.simulation, "simulate", broken)
    failed = run_point(None, shorter, points[1], str(out / "points" / "p0001"))
    assert failed["status"] == "failed" and "out of memory" in failed["reason"]
    assert not (out / "points" / "p0001" / "results.csv").exists()  # the old run's is gone
    kept = (out / "points" / "p0000" / "summary.json").stat().st_mtime_ns
    rows = run_sweep(None, points, out, overrides=shorter, scheduler=cluster, progress=False)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert (out / "points" / "p0001" / "results.csv").exists()
    assert (out / "points" / "p0000" / "summary.json").stat().st_mtime_ns == kept  # reused


def test_workers_below_one_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match=r"workers = 0: must be an integer >= 1"):
        run_sweep(None, sweep_points({"material.E": ["7e5"]}), tmp_path / "out", workers=0)
    assert not (tmp_path / "out").exists()
