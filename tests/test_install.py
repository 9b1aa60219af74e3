"""The installed package is the tested package: the wheel carries what the code reads at run time,
the README's set-up runs as written on a fresh clone, and the installed ``ancf`` builds an FMU
that fmpy runs twice in one process.

The wheel and set-up tests work on a ``git clone`` of the checkout in a temporary folder outside
it, so they test the **committed** state (HEAD), as a new user or CI gets it: uncommitted or
untracked files do not count. They skip when git or the repository's history is unavailable
(e.g. tests run from an unpacked sdist). The set-up test installs the project into a fresh
virtual environment from the package index: about 35 s with a warm pip cache (2026-12-21, this
test with ``--durations``).

README's second set-up command (install with the test extra, run the tests) is what ``.ci/run``
runs; it is compared with ``.ci/run`` line by line, not run (it would run this suite again).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ancf_core.engine import codecache

REPO = Path(__file__).resolve().parents[1]
ANCF = Path(sys.executable).parent / "ancf"  # the installed console script of this interpreter
README = (REPO / "README.md").read_text()
PACKAGES = ("casadi_models", "ancf_core", "fmu")
SETUP = README[README.index("## Set-up on a fresh machine"):]
SETUP = SETUP[:SETUP.index("\n## ")]
SETUP_COMMANDS = [block.strip() for block in re.findall(r"```\n(.*?)```", SETUP, flags=re.S)]
SHORT_RUN = "--set solver.t_end=0.05"  # s: what is checked is that it runs, not the physics
TIMEOUT = 1200  # s: a fresh venv's install downloads casadi, scipy, matplotlib on a cold cache


def _git_available() -> bool:
    if shutil.which("git") is None:
        return False
    done = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--git-dir"],
                          capture_output=True, text=True)
    return done.returncode == 0


needs_git = pytest.mark.skipif(not _git_available(),
                               reason="git or the repository's .git is unavailable: cannot clone "
                                      "the committed state or list the tracked files")


def user_env(cache: Path) -> dict[str, str]:
    """The environment of a new user: no ``ANCF_DISABLE_COMPILE`` (tests/conftest.py sets it for
    the suite), a fresh library cache (so the first compile runs and reads the installed C
    files), and nothing that would point Python at the checkout."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("ANCF_DISABLE_COMPILE", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["ANCF_CACHE_DIR"] = str(cache)
    return env


def run(argv, cwd: Path, env=None) -> subprocess.CompletedProcess:
    """Run ``argv`` from ``cwd`` (outside the checkout); fails with the stderr tail if it fails."""
    assert REPO not in cwd.resolve().parents, f"{cwd} is inside the checkout {REPO}"
    done = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)
    assert done.returncode == 0, \
        f"{shlex.join(map(str, argv))}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture
def clone(tmp_path) -> Path:
    """A clone of the checkout's committed state in a temporary folder."""
    run(["git", "clone", "-q", REPO, tmp_path / "clone"], tmp_path)
    return tmp_path / "clone"


# --- the wheel carries every file of the packages -----------------------------------------------

@needs_git
def test_the_wheel_carries_every_tracked_file_of_the_packages(clone, tmp_path):
    run([sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "-q", "-w", tmp_path / "wheel"],
        clone)
    wheel, = (tmp_path / "wheel").glob("ancf_beam-*.whl")
    inside = set(zipfile.ZipFile(wheel).namelist())
    tracked = run(["git", "ls-files", *PACKAGES], clone).stdout.split()
    runtime = [f for f in tracked if not f.endswith(".py")]
    assert "ancf_core/engine/ida_driver.c" in runtime and "fmu/status_shim.c" in runtime  # the listing
    missing = [f for f in tracked if f not in inside]
    assert not missing, f"{wheel.name} lacks {missing}: add them to [tool.setuptools.package-data]"


# --- the README's set-up, as written -------------------------------------------------------------

def test_readme_has_two_setup_commands():
    assert len(SETUP_COMMANDS) == 2, SETUP_COMMANDS


def shortened(command: str) -> str:
    """``command`` with :data:`SHORT_RUN` appended to its one ``ancf run`` (a later ``--set``
    wins), the only change made to the README's line."""
    parts = [p.strip() for p in command.split("&&")]
    runs = [k for k, p in enumerate(parts)
            if shlex.split(p)[:2] in (["ancf", "run"], [".venv/bin/ancf", "run"])]
    assert len(runs) == 1, f"expected one `ancf run` in {command!r}"
    parts[runs[0]] += f" {SHORT_RUN}"
    return " && ".join(parts)


@needs_git
def test_readme_first_setup_command_runs_on_a_fresh_clone(clone, tmp_path):
    command = shortened(SETUP_COMMANDS[0])
    run(["bash", "-c", command], clone, env=user_env(tmp_path / "cache"))

    info = json.loads((clone / "results" / "run.json").read_text())
    assert info["status"] == "ok", info.get("failure")
    rows = (clone / "results" / "results.csv").read_text().splitlines()
    assert len(rows) > 2, rows  # a header and the states from t = 0 on
    if codecache.compiler() is not None:
        # a user with a C compiler gets the compiled engine: an interpreted run here means the
        # installed package could not compile (e.g. a C file missing from the wheel)
        assert info["solver"]["compiled"] is True


def test_readme_test_command_is_what_ci_runs():
    lines = [line.strip() for line in (REPO / ".ci" / "run").read_text().splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    steps = [p.strip() for p in SETUP_COMMANDS[1].split("&&")]
    assert lines[-len(steps):] == steps, f".ci/run ends with {lines[-len(steps):]}, README: {steps}"
    assert "rm -rf .venv" in lines  # a fresh environment, as on a fresh machine


# --- the installed ancf builds an FMU that runs twice in one importer -----------------------------

RUN_TWICE = """
import sys
import numpy as np
from fmpy import simulate_fmu

runs = [simulate_fmu(sys.argv[1], output_interval=0.01) for _ in range(2)]
np.savez(sys.argv[2], first=runs[0], again=runs[1])
"""


def test_installed_ancf_builds_an_fmu_that_fmpy_runs_twice(tmp_path):
    env = user_env(tmp_path / "cache")
    work = tmp_path / "work"
    work.mkdir()
    run([ANCF, "fmu", "build", "--set", "beam.elements=2", "--set", "solver.t_end=0.1",
         "--out", "pendulum.fmu"], work, env)
    run([sys.executable, "-c", RUN_TWICE, "pendulum.fmu", "runs.npz"], work, env)
    with np.load(work / "runs.npz") as saved:
        first, again = saved["first"], saved["again"]
    assert first["time"][-1] == pytest.approx(0.1)
    assert abs(first["tip_y"][-1]) > 1e-3  # the pendulum fell
    # bit for bit: the same FMU with the same inputs is deterministic, so any difference is
    # state left over from the first run (tests/fmu/test_repeated_runs.py: the same in-process)
    assert first.dtype == again.dtype
    for name in first.dtype.names:
        assert np.array_equal(first[name], again[name]), name


# --- an older Python is told which Python it needs ------------------------------------------------

def _backend():
    """build_backend/ancf_build_backend.py, loaded from the checkout by path (pip loads it the
    same way, through pyproject's ``backend-path``)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "ancf_build_backend_under_test", REPO / "build_backend" / "ancf_build_backend.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("hook", [
    "get_requires_for_build_wheel", "prepare_metadata_for_build_wheel", "build_wheel",
    "get_requires_for_build_editable", "prepare_metadata_for_build_editable", "build_editable"])
def test_every_build_hook_tells_python_3_10_what_it_needs(hook, monkeypatch):
    import inspect
    from collections import namedtuple

    backend = _backend()
    version = namedtuple("version_info", "major minor micro releaselevel serial")
    monkeypatch.setattr(backend.sys, "version_info", version(3, 10, 13, "final", 0))
    required = [p for p in inspect.signature(getattr(backend, hook)).parameters.values()
                if p.default is inspect.Parameter.empty]
    with pytest.raises(SystemExit, match=r"ancf-beam requires Python >= 3\.11, this is 3\.10"):
        getattr(backend, hook)(*["unused"] * len(required))


def _python_3_10() -> str | None:
    """A working ``python3.10`` on PATH (a pyenv shim without that version does not count)."""
    found = shutil.which("python3.10")
    if found and subprocess.run([found, "-c", "pass"], capture_output=True).returncode == 0:
        return found
    return None


@pytest.mark.skipif(_python_3_10() is None, reason="no working python3.10 on PATH")
def test_pip_on_python_3_10_says_it_needs_3_11(tmp_path):
    """End to end, as a user on 3.10 meets it: the venv's own pip, the checkout as the source."""
    subprocess.run([_python_3_10(), "-m", "venv", str(tmp_path / "v")], check=True)
    done = subprocess.run([str(tmp_path / "v" / "bin" / "pip"), "install", str(REPO)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT)
    assert done.returncode != 0
    assert "ancf-beam requires Python >= 3.11, this is 3.10" in done.stdout + done.stderr
