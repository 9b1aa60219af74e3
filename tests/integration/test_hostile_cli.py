"""Hostile ends of the ``ancf`` command line: crashes, signals, unusable ``--out`` values,
folders holding the user's own files, a failing FMU build, a missing extra.

Each must end with one line on stderr naming what went wrong (status 1 or 2, 128 + signal for a
signal), no traceback, nothing of the user's replaced, and a run.json that says how the run ended.
"""

import json
import os
import signal
import subprocess
import sys

import pytest

from ancf_core.cli import main

pytestmark = pytest.mark.integration

SHORT = ["--set", "beam.elements=4", "--set", "solver.t_end=0.05", "--set", "solver.compiled=false"]
INVALID = 2  # exit status of bad input (scene, options, --out)
FAILED = 1  # exit status of a run that failed, a missing extra, an unexpected error


def _run(out, *extra):
    return main(["run", "--out", str(out), "--no-plots", *SHORT, *extra])


def _one_line(err: str) -> str:
    """The single message line of ``err`` (the notices of a first compile aside)."""
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("ancf: ") and "Poisson" not in ln]
    assert len(lines) == 1, err
    return lines[0]


def _info(out):
    return json.loads((out / "run.json").read_text())


# --- any exception in a run: one line, status 1, run.json says failed with the reason


def _crash_after_rows(monkeypatch, rows: int):
    """Make the run's output callback raise after ``rows`` rows: a crash inside the run."""
    import ancf_core.run.simulation as simulation

    real = simulation.simulate

    def crashing(scene, *args, on_output=None, **kwargs):
        def output(t, e, v):
            if output.calls == rows:
                raise RuntimeError("disk on fire\nsecond line")
            output.calls += 1
            on_output(t, e, v)
        output.calls = 0
        return real(scene, *args, on_output=output, **kwargs)

    monkeypatch.setattr(simulation, "simulate", crashing)


def test_a_crash_inside_the_run_is_one_line_and_recorded(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("ANCF_DEBUG", raising=False)
    _crash_after_rows(monkeypatch, 3)
    assert _run(tmp_path) == FAILED
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("ancf: run failed: RuntimeError: disk on fire; second line"), line
    info = _info(tmp_path)
    assert info["status"] == "failed" and info["failure"] == "RuntimeError: disk on fire; second line"
    assert info["t_reached"] == pytest.approx(0.02)  # rows at 0, 0.01, 0.02 were written
    assert len((tmp_path / "results.csv").read_text().splitlines()) == 1 + 3


def test_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ANCF_DEBUG", "1")
    _crash_after_rows(monkeypatch, 1)
    assert _run(tmp_path) == FAILED
    err = capsys.readouterr().err
    assert "Traceback" in err and err.rstrip().splitlines()[-1].startswith("ancf: run failed: ")


def test_a_crash_before_the_first_output_is_recorded(tmp_path, capsys, monkeypatch):
    import ancf_core.model.build as model

    def broken(scene):
        raise MemoryError("no room for the Jacobian")

    monkeypatch.setattr(model, "build_model", broken)
    assert _run(tmp_path) == FAILED
    assert "MemoryError: no room for the Jacobian" in _one_line(capsys.readouterr().err)
    info = _info(tmp_path)
    assert info["status"] == "failed" and info["written"] == ["run.json"]


def test_a_crash_after_the_run_turns_ok_into_failed(tmp_path, capsys, monkeypatch):
    """The plots come after run.json says "ok": a crash there must not leave "ok"."""
    import ancf_core.run.plots as plots

    def broken(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plots, "plot_all", broken)
    assert main(["run", "--out", str(tmp_path), *SHORT]) == FAILED
    assert "OSError: [Errno 28] No space left on device" in _one_line(capsys.readouterr().err)
    assert _info(tmp_path)["status"] == "failed"


def test_an_interrupt_while_the_model_is_built_exits_with_the_signal(tmp_path, capsys,
                                                                     monkeypatch):
    import ancf_core.model.build as model

    def killed(scene):
        os.kill(os.getpid(), signal.SIGTERM)  # the handler raises at the next bytecode
        raise AssertionError("SIGTERM was not handled")

    monkeypatch.setattr(model, "build_model", killed)
    assert _run(tmp_path) == 128 + signal.SIGTERM
    _one_line(capsys.readouterr().err)
    info = _info(tmp_path)
    assert info["status"] == "interrupted" and "SIGTERM" in info["failure"]


# --- SIGTERM and SIGHUP stop a running run at an output: 128 + signal, run.json says which
INTERRUPT_AFTER = 0.5  # s after the first rows: the 20 s interpreted run is far from done


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_signal_ends_with_its_status_and_is_recorded(tmp_path, name):
    import time

    from .test_cli import _wait_until_stepping

    cmd = [sys.executable, "-c", "import sys; from ancf_core.cli import main; sys.exit(main())",
           "run", "--out", str(tmp_path), "--no-plots", "--set", "beam.elements=4",
           "--set", "solver.t_end=20", "--set", "solver.compiled=false"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_until_stepping(tmp_path / "results.csv")
    time.sleep(INTERRUPT_AFTER)
    signum = getattr(signal, name)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, (out, err)
    assert "Traceback" not in err
    info = _info(tmp_path)
    assert info["status"] == "interrupted" and name in info["failure"]
    assert 0 < info["t_reached"] < 20


# --- --out values that cannot be a folder: an OutputError naming --out, nothing built

LONG_NAME = "a" * 300  # NAME_MAX is 255 on Linux file systems: ENAMETOOLONG


@pytest.mark.parametrize("out, text", [
    ("/proc/x", "cannot be created in /proc"),
    ("~nonexistentuser/x", "no user 'nonexistentuser'"),
    (LONG_NAME, "(300 characters): cannot be created"),
], ids=["proc", "unknown user", "name too long"])
def test_an_impossible_out_is_one_line_naming_out(tmp_path, capsys, monkeypatch, out, text):
    monkeypatch.chdir(tmp_path)
    assert _run(out) == INVALID
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("ancf: --out ") and text in line, line
    assert list(tmp_path.iterdir()) == []


def test_a_too_long_fmu_name_is_one_line_naming_out(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path / f"{LONG_NAME}.fmu")]) == INVALID
    assert "--out " in _one_line(capsys.readouterr().err)


# --- a folder that holds what a run would replace, not written by an earlier run: refused


@pytest.mark.parametrize("name", ["run.json", "results.csv"])
def test_a_folder_of_a_written_name_is_refused(tmp_path, capsys, name):
    (tmp_path / name).mkdir()
    (tmp_path / name / "inside.txt").write_text("mine")
    assert _run(tmp_path) == INVALID
    line = _one_line(capsys.readouterr().err)
    assert f"holds {name}, not written by an earlier run" in line, line
    assert (tmp_path / name / "inside.txt").read_text() == "mine"


def test_a_scene_link_to_the_input_is_refused_and_the_scene_kept(tmp_path, capsys):
    from ancf_core.scene import dump_scene, load_scene

    scene = tmp_path / "my_scene.toml"
    text = "# my commented scene\n" + dump_scene(load_scene(None))
    scene.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "scene.toml").symlink_to(scene)
    assert main(["run", str(scene), "--out", str(out), "--no-plots", *SHORT]) == INVALID
    assert "would overwrite its input" in _one_line(capsys.readouterr().err)
    assert scene.read_text() == text


@pytest.mark.parametrize("name, content", [("results.csv", "time,tip_x\n0,1\n"),
                                           ("energy.png", "my own plot")])
def test_a_folder_with_the_users_own_files_is_refused(tmp_path, capsys, name, content):
    (tmp_path / name).write_text(content)
    assert main(["run", "--out", str(tmp_path), *SHORT]) == INVALID
    assert f"holds {name}" in _one_line(capsys.readouterr().err)
    assert (tmp_path / name).read_text() == content and not (tmp_path / "run.json").exists()


def test_a_link_of_a_written_name_is_never_written_through(tmp_path, capsys):
    mine = tmp_path / "mine.csv"
    mine.write_text("my data\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").symlink_to(mine)  # no run.json lists it: refused
    assert _run(out) == INVALID
    assert "holds results.csv" in _one_line(capsys.readouterr().err)
    (out / "results.csv").unlink()
    assert _run(out) == 0
    (out / "results.csv").unlink()
    (out / "results.csv").symlink_to(mine)  # listed by the earlier run: the link is replaced
    assert _run(out) == 0
    assert mine.read_text() == "my data\n"
    assert not (out / "results.csv").is_symlink()


def test_a_plot_added_after_a_no_plots_run_is_kept(tmp_path, capsys):
    assert _run(tmp_path) == 0
    (tmp_path / "energy.png").write_text("my own plot")
    assert main(["run", "--out", str(tmp_path), *SHORT]) == INVALID
    assert "holds energy.png" in _one_line(capsys.readouterr().err)
    assert (tmp_path / "energy.png").read_text() == "my own plot"


def test_static_lists_what_it_wrote_so_that_it_can_run_again(tmp_path, capsys):
    from pathlib import Path

    # the pinned pendulum has no equilibrium near its reference: static fails, and says so
    assert main(["static", "--out", str(tmp_path), "--steps", "1", "--set", "beam.elements=4",
                 "--set", "solver.compiled=false"]) == FAILED
    assert _info(tmp_path)["status"] == "failed"
    cantilever = Path(__file__).resolve().parents[2] / "examples/scenes/cantilever_tip_force.toml"
    for _ in range(2):  # the folder of an earlier static run is ours to replace
        assert main(["static", str(cantilever), "--out", str(tmp_path), "--steps", "1",
                     "--set", "beam.element=cable", "--set", "solver.compiled=false"]) == 0
    info = _info(tmp_path)
    assert info["status"] == "ok" and set(info["written"]) == {"static.csv", "run.json"}


# --- a failing FMU build leaves nothing at --out; an FMU there before is kept


def test_a_failed_fmu_build_leaves_no_file(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pythonfmu")
    import fmu.build

    def broken(path):
        assert path.exists() and path.stat().st_size > 0  # the FMU was half built
        raise RuntimeError("the compiler died")

    monkeypatch.setattr(fmu.build, "_install_status_shim", broken)
    out = tmp_path / "beam.fmu"
    assert main(["fmu", "build", "--set", "beam.elements=2", "--out", str(out)]) == FAILED
    assert "fmu build failed: RuntimeError: the compiler died" in _one_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []
    out.write_bytes(b"an earlier FMU")
    assert main(["fmu", "build", "--set", "beam.elements=2", "--out", str(out)]) == FAILED
    assert [p.name for p in tmp_path.iterdir()] == ["beam.fmu"]
    assert out.read_bytes() == b"an earlier FMU"


# --- a missing extra: one line naming the pip extra, before anything is built


@pytest.mark.parametrize("argv, module, extra", [
    (["sweep", "--vary", "material.E=1e6,2e6"], "dask", "ancf sweep needs dask: pip install "
                                                        "'ancf-beam[sweep]'"),
    (["fmu", "build"], "pythonfmu", "ancf fmu build needs pythonfmu: pip install "
                                    "'ancf-beam[fmu]'"),
])
def test_a_missing_extra_names_it(tmp_path, capsys, monkeypatch, argv, module, extra):
    monkeypatch.setitem(sys.modules, module, None)  # "import dask" raises ImportError
    out = tmp_path / ("out.fmu" if "fmu" in argv else "out")
    assert main([*argv, "--out", str(out)]) == FAILED
    assert _one_line(capsys.readouterr().err) == f"ancf: {extra}"
    assert not out.exists()
