"""The ``ancf`` command line end to end: files written, bad input reported, failures kept.

Every bad-input case must exit with status 2 and name the problem on stderr, with no traceback;
a failing integration exits non-zero, says when and why it stopped, and keeps what it computed.
"""

import json

import numpy as np
import pytest

from ancf_core.engine.accuracy import fastest_frequency, settings_for

from ancf_core.engine.options import SolverOptions
from ancf_core.cli import main
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.integration

SHORT = ["--set", "solver.t_end=0.05", "--set", "solver.compiled=false"]  # ~0.3 s
INVALID = 2  # exit status of a scene that cannot be simulated
PLOTS = ("tip_position.png", "energy.png", "configurations.png", "ry_norm.png")
FAILING = ["--set", "beam.elements=4", "--set", "outputs.ry_norm_at=[]",
           "--set", "solver.t_end=3.0", "--set", "solver.max_steps=90",
           "--set", "solver.compiled=false",
           # steps per 0.01 s output at these tolerances, measured: at most 71 up to 0.5 s (the
           # start at order 1), 107 between 2.5 and 3 s: max_steps = 90 stops after 0.5 s
           "--set", "solver.rtol=1e-6", "--set", "solver.atol=1e-8"]
CSV_DIGITS = 1e-10  # results.csv is written with 12 significant digits; values are O(1-100)


def _run(tmp_path, *extra):
    return main(["run", "--out", str(tmp_path), *SHORT, *extra])


def _csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_run_writes_results_scene_and_run_info(tmp_path, capsys):
    assert _run(tmp_path, "--no-plots") == 0
    scene = load_scene(None, overrides=["solver.t_end=0.05", "solver.compiled=false"])
    header, rows = _csv(tmp_path / "results.csv")
    assert tuple(header) == build_model(scene).output_names
    assert rows[:, 0] == pytest.approx(np.arange(6) * 0.01)
    written = load_scene(tmp_path / "scene.toml")
    assert written.solver.t_end == 0.05
    assert written == scene
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "ok" and info["t_reached"] == pytest.approx(0.05)
    assert not list(tmp_path.glob("*.png"))
    assert "wrote" in capsys.readouterr().out


def test_run_writes_plots(tmp_path):
    assert _run(tmp_path) == 0
    for name in PLOTS:
        assert (tmp_path / name).stat().st_size > 0, name


BAD_INPUT = {
    "misspelt key": (["beam.elemnts=6"], ["'beam.elemnts'", "did you mean 'beam.elements'?"]),
    "E = 0": (["material.E=0"], ["material.E = 0: must lie in (0, 1e+15] Pa"]),
    "E < 0": (["material.E=-7e5"], ["material.E = -700000.0: must lie in (0"]),
    "rho = 0": (["material.rho=0.0"], ["material.rho = 0.0: must lie in (0, 1e+06]"]),
    "rho < 0": (["material.rho=-5540"], ["material.rho = -5540: must lie in (0"]),
    "nu = 0.5": (["material.nu=0.5"], ["material.nu = 0.5: must lie in (-1, 0.5)"]),
    "nu = -1": (["material.nu=-1"], ["material.nu = -1: must lie in (-1, 0.5)"]),
    "nu > 0.5": (["material.nu=0.7"], ["material.nu = 0.7: must lie in (-1, 0.5)"]),
    "elements float": (["beam.elements=6.5"], ["beam.elements = 6.5: expected an integer"]),
    "elements 6.0": (["beam.elements=6.0"], ["beam.elements = 6.0", "write 6, not 6.0"]),
    "elements 0": (["beam.elements=0"], ["beam.elements = 0: must be >= 1"]),
    "joint past the tip": (["joints[0].at=13"], ["joints[0].at = 13: node does not exist"]),
    "joint before the root": (["joints[0].at=-1"], ["joints[0].at = -1: node does not exist"]),
    "joint name": (["joints[0].at=tipp"], ["joints[0].at = 'tipp'", "did you mean 'tip'?"]),
    "t_end = 0": (["solver.t_end=0"], ["solver.t_end = 0: must be > 0"]),
    "t_end < 0": (["solver.t_end=-1.0"], ["solver.t_end = -1.0: must be > 0"]),
    "rtol = 0": (["solver.rtol=0"], ["solver.rtol = 0: must be > 0"]),
    "atol < 0": (["solver.atol=-1e-8"], ["solver.atol = -1e-08: must be > 0"]),
    "several at once": (["material.E=0", "material.nu=0.7", "beam.elemnts=6", "solver.rtol=0"],
                        ["material.E = 0", "material.nu = 0.7", "did you mean 'beam.elements'?",
                         "solver.rtol = 0"]),
}


@pytest.mark.parametrize("settings, expected", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_exits_2_and_names_the_problem(tmp_path, capsys, settings, expected):
    overrides = [arg for s in settings for arg in ("--set", s)]
    assert main(["run", "--out", str(tmp_path / "out"), "--no-plots", *overrides]) == INVALID
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    assert captured.err.count("invalid scene") == 1  # one message, however many problems
    for text in expected:
        assert text in captured.err, (text, captured.err)
    assert len([ln for ln in captured.err.splitlines() if ln.lstrip().startswith("- ")]) >= \
        len(settings)
    assert not (tmp_path / "out").exists()  # nothing is run or written


def test_failing_integration_reports_and_keeps_the_rows_before(tmp_path, capsys):
    status = main(["run", "--out", str(tmp_path), "--no-plots", *FAILING])
    captured = capsys.readouterr()
    assert status != 0 and status != INVALID
    assert "Traceback" not in captured.err
    header, rows = _csv(tmp_path / "results.csv")
    t_reached = rows[-1, 0]
    assert 0.0 < t_reached < 3.0  # the outputs before the failure are kept, the run did not finish
    assert f"after t = {t_reached:g} s" in captured.err
    assert "IDA_TOO_MUCH_WORK" in captured.err  # the solver's reason
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed" and info["t_reached"] == pytest.approx(t_reached)
    # The kept rows are those of the same run without the step limit.
    full = tmp_path / "full"
    overrides = [a if a != "solver.max_steps=90" else "solver.max_steps=100000" for a in FAILING]
    assert main(["run", "--out", str(full), "--no-plots", *overrides]) == 0
    _, reference = _csv(full / "results.csv")
    assert np.abs(rows - reference[: len(rows)]).max() < CSV_DIGITS * np.abs(reference).max()


def test_last_chunk_stops_at_t_end():
    steps = {}
    for t_end in (1.5, 2.0):
        scene = load_scene(None, overrides=["beam.elements=4", "outputs.ry_norm_at=[]",
                                            f"solver.t_end={t_end}"])
        steps[t_end] = simulate(scene, SolverOptions.of(scene, compiled=False),
                                progress=False).stats["nsteps"]
    assert steps[1.5] < steps[2.0], steps


def test_cache_lists_and_clears_the_compiled_libraries(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    for name in ("ancf_0123.so", "ancf_4567.so"):
        (tmp_path / name).write_bytes(b"\0" * 1000)
    (tmp_path / "notes.txt").write_text("not a library: left alone")
    assert main(["cache"]) == 0
    assert f"{tmp_path}: 2 compiled model libraries" in capsys.readouterr().out
    assert main(["cache", "--clear"]) == 0
    assert "removed 2 libraries" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_run_reports_whether_the_model_ran_compiled(tmp_path, capsys):
    assert _run(tmp_path) == 0  # SHORT sets solver.compiled = false
    assert "(index1, interpreted)" in capsys.readouterr().out


# --- the output folder: checked before anything is built, never a file the run did not write


def test_a_scene_inside_the_output_folder_is_refused_and_kept(tmp_path, capsys):
    from pathlib import Path

    scene = tmp_path / "scene.toml"
    text = "# my commented scene\n" + (Path(__file__).resolve().parents[2] / "examples" /
                                        "scenes" / "pendulum_6el.toml").read_text()
    scene.write_text(text)
    assert main(["run", str(scene), "--out", str(tmp_path), "--no-plots", *SHORT]) == INVALID
    assert "would overwrite its input" in capsys.readouterr().err
    assert scene.read_text() == text and not (tmp_path / "results.csv").exists()


@pytest.mark.parametrize("out, text", [("", "give a folder name"), ("FILE", "is a file"),
                                       ("FILE/sub", "needs the folder")])
def test_an_unusable_output_folder_is_refused_before_the_run(tmp_path, capsys, out, text):
    (tmp_path / "FILE").write_text("x")
    out = out.replace("FILE", str(tmp_path / "FILE"))
    assert main(["run", "--out", out, *SHORT]) == INVALID
    err = capsys.readouterr()
    assert text in err.err and "Traceback" not in err.err + err.out
    assert "elements" not in err.out  # nothing was built (the model summary is not printed)


def test_a_reused_folder_holds_no_file_of_the_earlier_run(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert _run(tmp_path) == 0  # with plots
    assert all((tmp_path / name).exists() for name in PLOTS)
    assert _run(tmp_path, "--no-plots") == 0
    assert not any((tmp_path / name).exists() for name in PLOTS)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert set(json.loads((tmp_path / "run.json").read_text())["written"]) == \
        {"results.csv", "scene.toml", "run.json"}


# --- interrupts: the first SIGINT or SIGTERM stops at the next output and keeps the results
# (SIGHUP too, and crashes: tests/integration/test_hostile_cli.py)
INTERRUPT_AFTER = 0.5  # s after the first rows: the 20 s interpreted run is far from done


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_run_at_an_output_and_keeps_it(tmp_path, signum):
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-c", "import sys; from ancf_core.cli import main; sys.exit(main())",
           "run", "--out", str(tmp_path), "--no-plots", "--set", "solver.t_end=20",
           "--set", "solver.compiled=false"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()  # the model summary: the run is being prepared
    # wait until it is stepping (a row after t = 0 in results.csv): a fixed sleep hit the
    # model's preparation on a loaded machine
    _wait_until_stepping(tmp_path / "results.csv")
    time.sleep(INTERRUPT_AFTER)
    proc.send_signal(getattr(signal, signum))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + getattr(signal, signum), (out, err)  # 130, 143: as a shell
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "interrupted" and 0 < info["t_reached"] < 20
    _, rows = _csv(tmp_path / "results.csv")
    assert rows[-1, 0] == pytest.approx(info["t_reached"])
    assert "Traceback" not in err


def _wait_until_stepping(csv, timeout=120.0):
    """Until ``csv`` holds a row after t = 0 (flushed every 0.5 s of wall time): a fixed sleep
    hit the model's preparation on a loaded machine."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if csv.exists() and len(csv.read_text().splitlines()) > 2:
            return
        time.sleep(0.1)


def test_a_killed_run_keeps_the_rows_it_computed(tmp_path):
    """SIGKILL cannot be caught: what survives is what the run streamed to results.csv, flushed
    every FLUSH_INTERVAL (0.5 s) of wall time, and a run.json saying the run never finished."""
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-c", "import sys; from ancf_core.cli import main; sys.exit(main())",
           "run", "--out", str(tmp_path), "--no-plots", "--set", "solver.t_end=20",
           "--set", "solver.compiled=false"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()
    _wait_until_stepping(tmp_path / "results.csv")
    time.sleep(INTERRUPT_AFTER)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "running"
    header, rows = _csv(tmp_path / "results.csv")
    assert header[0] == "time" and len(rows) >= 2
    assert np.all(np.diff(rows[:, 0]) > 0) and rows[-1, 0] < 20


def test_the_streamed_rows_are_the_rows_of_the_finished_file(tmp_path):
    from ancf_core.run.results import ResultsStream, write_csv

    scene = load_scene(None, overrides=["solver.t_end=0.05", "solver.compiled=false"])
    model = build_model(scene)
    with ResultsStream(tmp_path, model) as stream:
        results = simulate(scene, model=model, on_output=stream)
    write_csv(tmp_path / "final.csv", results.data)
    assert (tmp_path / "results.csv").read_text() == (tmp_path / "final.csv").read_text()


def test_an_interrupt_before_the_run_returns_leaves_an_interrupted_run_json(tmp_path):
    """A Ctrl-C that lands while the run is still being prepared (before its first output) does
    not leave run.json saying "running"."""
    from ancf_core.run.results import ResultsStream

    model = build_model(load_scene(None, overrides=["solver.compiled=false"]))
    with pytest.raises(KeyboardInterrupt):
        with ResultsStream(tmp_path, model):
            raise KeyboardInterrupt
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "interrupted" and info["t_reached"] is None


def test_a_bad_scene_file_is_named_in_the_message(tmp_path, capsys):
    scene = tmp_path / "typo.toml"
    from ancf_core.scene import dump_scene

    scene.write_text(dump_scene(load_scene(None)).replace("nu = 0.3", "nu = 0.7"))
    assert main(["info", str(scene)]) == INVALID
    err = capsys.readouterr().err
    assert str(scene) in err and "material.nu = 0.7" in err


def test_check_writes_its_estimate_into_run_info(tmp_path, capsys):
    assert _run(tmp_path, "--no-plots", "--check") == 0
    check = json.loads((tmp_path / "run.json").read_text())["solver"]["check"]
    assert check["horizon"] is None and 0 < check["position_error_max"] < 1e-5
    # the check runs the mapping at a hundredth of the accuracy
    scene = load_scene(None)
    tight = settings_for(scene.solver.accuracy / 100, scene.beam.length,
                         fastest_frequency(scene.beam, scene.material))
    assert check["reference_rtol"] == pytest.approx(tight["rtol"])
    assert check["requested_m"] == scene.solver.accuracy and check["within_request"]
    assert f"check at rtol {tight['rtol']:g}" in capsys.readouterr().out


def test_info_tells_the_mode_the_bdf_order_is_chosen_on(capsys):
    assert main(["info"]) == 0
    scene = load_scene(None)
    fastest = fastest_frequency(scene.beam, scene.material)
    assert f"fastest mode BDF-5 would resolve: {fastest:.4g} rad/s" in capsys.readouterr().out
