"""The code cache: its key tells structures apart, ignores what does not enter the code, and a
compiler failure or a foreign library never leads to integrating the wrong model."""

import logging
import os
import stat

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine import codecache, trust
from ancf_core.engine.stepper import Stepper, engine_key, engine_request
from casadi_models.implicit import implicit_dae
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

BASE = ["beam.elements=2", "solver.t_end=0.02", "outputs.ry_norm_at=[]"]
needs_cc = pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")


def key_of(*overrides, role="chunk-index1", inputs=None):
    model = build_model(load_scene(None, overrides=[*BASE, *overrides]), inputs=inputs)
    return codecache.model_key(model, role)


def test_key_ignores_tolerances_output_grid_name_and_the_compile_setting():
    base = key_of()
    for override in ("solver.rtol=1e-3", "solver.atol=1e-9", "solver.t_end=5", "solver.dt_out=0.001",
                     "solver.max_order=2", "solver.compiled=false", "scene.name='other'",
                     "scene.description='x'"):
        assert key_of(override) == base, override


@pytest.mark.parametrize("override", [
    "material.nu=0.25", "material.rho=5000", "material.damping=1e-3",
    "material.law='svk_split'", "beam.elements=3", "beam.length=1.0", "beam.height=0.07",
    "beam.element='cable'", "beam.angle=0.1", "outputs.ry_norm_at=[0.6]",
    "joints=[{kind='clamp', at='root'}]", "loads=[{kind='moment', at='tip', value=1.0}]"])
def test_key_tells_apart_every_change_of_the_model(override):
    assert key_of(override) != key_of()


def test_key_ignores_the_numbers_that_are_parameters():
    """E, g, the damping's time constant and the loads' values are entries of u, not code."""
    assert key_of("material.E=0.8e6") == key_of("gravity.g=50") == key_of()
    damped = key_of("material.damping=1e-3")
    assert key_of("material.damping=2e-2") == damped
    moment = key_of("loads=[{kind='moment', at='tip', value=1.0}]")
    assert key_of("loads=[{kind='moment', at='tip', value=-3.0}]") == moment
    force = key_of("loads=[{kind='force', at='tip', value=[0.0, -1.0]}]")
    assert key_of("loads=[{kind='force', at='tip', value=[2.0, 5.0]}]") == force != moment


@pytest.mark.expected_warning("a coarse shear mesh, slender elements: the locking warning is right and beside the point")
@needs_cc
def test_a_sweep_over_parameters_compiles_once_and_uses_their_values(tmp_path, monkeypatch):
    """A second E, g and tip force load the first run's libraries, and integrate the second
    scene: the same step counts and tip as its own interpreted run (compiled and interpreted
    agree to round-off, tests/integration/test_compiled.py)."""
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    loads = "loads=[{kind='force', at='tip', value=[0.0, -%g]}]"
    first = load_scene(None, overrides=[*BASE, loads % 1.0])
    simulate(first, SolverOptions.of(first, compiled=True),
             progress=False)
    libraries = codecache.libraries()
    other = load_scene(None, overrides=[*BASE, loads % 3.0, "material.E=2.1e6", "gravity.g=50"])
    a = simulate(other, SolverOptions.of(other, compiled=True), progress=False)
    assert codecache.libraries() == libraries  # nothing compiled
    b = simulate(other, SolverOptions.of(other, compiled=False), progress=False)
    assert a.stats["nfevals"] == b.stats["nfevals"]  # the same step sequence
    for name in ("tip_x", "tip_y", "pin_fy", "energy_strain", "energy_potential"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-9, atol=1e-12, err_msg=name)


def test_key_tells_apart_uses_and_inputs():
    assert key_of(role="chunk-ggl") != key_of()
    assert key_of(role="outputs") != key_of()
    assert key_of(inputs=("root_torque",)) != key_of()


def test_auto_needs_a_compiler_and_respects_the_switch(monkeypatch):
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "1")
    assert codecache.use_compiled("auto") is False
    assert codecache.use_compiled(True) is True and codecache.use_compiled(False) is False
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    monkeypatch.setattr(codecache, "compiler", lambda: None)
    assert codecache.use_compiled("auto") is False
    with pytest.raises(ValueError, match="solver.compiled = 'sometimes'"):
        codecache.use_compiled("sometimes")


def failing_compiler(tmp_path) -> str:
    cc = tmp_path / "cc"
    cc.write_text("#!/bin/sh\necho 'error: this compiler always fails' >&2\nexit 3\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    return str(cc)


@pytest.mark.expected_warning("the fallback warning is what is tested (and a coarse shear mesh locks)")
def test_compiler_failure_falls_back_with_auto_and_raises_with_true(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    monkeypatch.setenv("CC", failing_compiler(tmp_path))
    scene = load_scene(None, overrides=BASE)
    with caplog.at_level(logging.WARNING):
        r = simulate(scene, SolverOptions.of(scene, compiled="auto"), progress=False)
    assert r.stats["compiled"] is False and r["time"][-1] == pytest.approx(0.02)
    assert "always fails" in caplog.text
    with pytest.raises(codecache.CompileError, match="exited with 3"):
        simulate(scene, SolverOptions.of(scene, compiled=True), progress=False)
    assert not list((tmp_path / "cache").glob("*.so"))  # no half library left behind


@pytest.mark.expected_warning("the fallback warning is what is tested")
@needs_cc
def test_a_foreign_library_under_the_key_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    small = build_model(load_scene(None, overrides=BASE))
    large = build_model(load_scene(None, overrides=[*BASE, "beam.elements=3"]))
    Stepper(small, SolverOptions.of(small.scene, compiled=True))
    (lib,) = [p for p in tmp_path.glob("*.so")
              if p.name == f"ancf_{engine_request(small, SolverOptions.of(small.scene)).key}.so"]
    key_l = engine_request(large, SolverOptions.of(large.scene)).key
    os.replace(lib, tmp_path / f"ancf_{key_l}.so")  # as if the key had collided,
    os.replace(codecache.digest_path(lib), codecache.digest_path(tmp_path / f"ancf_{key_l}.so"))
    with pytest.raises(codecache.CompileError, match="does not match the model"):
        Stepper(large, SolverOptions.of(large.scene, compiled=True))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    auto = SolverOptions.of(large.scene, compiled="auto")
    assert Stepper(large, auto).compiled is False  # falls back


@needs_cc
def test_library_functions_match_the_symbolic_ones(tmp_path, monkeypatch):
    """The generated C of the engine's residual and Newton matrix against the CasADi graph, at a
    random state."""
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    model = build_model(load_scene(None, overrides=BASE))
    request = engine_request(model, SolverOptions.of(model.scene))
    f, J = (codecache.load(request)[0][name] for name in request.names)
    dae = implicit_dae(model.system, "index1")
    rng = np.random.default_rng(1)
    y, yp = rng.normal(size=dae.size), rng.normal(size=dae.size)
    args = [0.3, y, yp, model.default_u()]
    np.testing.assert_allclose(np.array(f(*args)), np.array(dae.residual(*args)),
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(np.array(J(*args, 7.0)), np.array(dae.newton_matrix(*args, 7.0)),
                               rtol=1e-12, atol=1e-9)


@pytest.mark.expected_warning("the rebuild warning is what is tested (and a coarse shear mesh locks)")
@needs_cc
@pytest.mark.parametrize("damage", ["truncated", "no_digest", "writable_by_others"])
def test_a_damaged_cached_library_is_rebuilt_not_loaded(tmp_path, monkeypatch, caplog, damage):
    """A library is loaded only when its SHA-256, recorded when it was built, matches and only
    its owner can write it; otherwise it is rebuilt (a truncated one crashed the process)."""
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    scene = load_scene(None, overrides=BASE)
    first = simulate(scene, SolverOptions.of(scene, compiled=True), progress=False)
    engine = engine_request(build_model(scene), SolverOptions.of(scene))
    lib = tmp_path / f"ancf_{engine.key}.so"
    if damage == "truncated":  # a new file over it: this process has the old one mapped, and
        # writing a mapped library in place is a bus error in the process that loaded it
        cut = lib.with_suffix(".cut")
        cut.write_bytes(lib.read_bytes()[:1000])
        os.replace(cut, lib)
    elif damage == "no_digest":
        codecache.digest_path(lib).unlink()
    else:
        lib.chmod(0o777)
    caplog.set_level(logging.WARNING, logger="ancf_core")
    again = simulate(scene, SolverOptions.of(scene, compiled=True), progress=False)
    assert "rebuilding" in caplog.text or "refusing" in caplog.text
    assert codecache.trusted(lib)
    np.testing.assert_array_equal(again["tip_y"], first["tip_y"])


def test_the_cache_folder_honours_xdg_and_is_absolute(tmp_path, monkeypatch):
    monkeypatch.delenv("ANCF_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert codecache.cache_dir() == tmp_path / "xdg" / "ancf-beam" / "lib"
    assert (codecache.cache_dir().stat().st_mode & 0o777) == 0o700
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("ANCF_CACHE_DIR", "relative/cache")
    assert codecache.cache_dir() == tmp_path / "relative" / "cache"


def test_a_half_written_library_of_a_dead_process_is_removed(tmp_path):
    import subprocess

    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f"ancf_0123.{dead.pid}.tmp"
    stale.write_bytes(b"half")
    mine = tmp_path / f"ancf_0456.{os.getpid()}.tmp"
    mine.write_bytes(b"in progress")
    codecache._clear_stale(tmp_path)
    assert not stale.exists() and mine.exists()


@needs_cc
def test_a_run_waits_for_a_concurrent_compile_of_its_library_and_does_not_repeat_it(
        tmp_path, monkeypatch):
    """The lock of a library is held by "another process" (here another open file, which flock
    treats alike); the run blocks, and once the other side has built the library and released
    the lock it loads that library instead of compiling a second one."""
    import fcntl
    import threading

    from ancf_core.engine.compiled import outputs_request

    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path))
    request = outputs_request(build_model(load_scene(None, overrides=BASE)))
    library = codecache.cache_dir() / f"ancf_{request.key}.so"
    compiled = []
    original = codecache._compile_all
    monkeypatch.setattr(codecache, "_compile_all", lambda jobs: (compiled.append(len(jobs)),
                                                                 original(jobs)))
    with open(codecache.lock_path(library), "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        run = threading.Thread(target=codecache.ensure, args=(request,))
        run.start()
        run.join(timeout=0.5)
        assert run.is_alive() and not library.exists()  # waiting, not compiling
        original([(request, library)])  # the other process's compile
    run.join(timeout=60)
    assert not run.is_alive() and codecache.trusted(library)
    assert compiled == [0]  # the waiting run found the library built: nothing compiled


@pytest.fixture
def compiling(monkeypatch):
    """``solver.compiled = "auto"`` compiles (the suite switches it off)."""
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")


@needs_cc
@pytest.mark.expected_warning("the fallback to interpreted code under test, and the coarse mesh's "
                              "locking warning")
def test_a_cache_folder_writable_by_others_is_refused_and_auto_runs_interpreted(
        tmp_path, monkeypatch, caplog, compiling):
    """A 0777 folder holding a library with its matching .sha256: anyone could have put it
    there (or swap it between the check and the load), so nothing of it is loaded."""
    from ancf_core.engine.compiled import outputs_request

    folder = tmp_path / "open"
    monkeypatch.setenv("ANCF_CACHE_DIR", str(folder))
    scene = load_scene(None, overrides=BASE)
    request = outputs_request(build_model(scene))
    library = codecache.ensure(request)[0]
    assert codecache.trusted(library)  # as built: a private folder
    folder.chmod(0o777)
    assert "writable by group or others" in codecache.distrust(library)
    with pytest.raises(codecache.CompileError, match="refusing the cache folder"):
        codecache.ensure(request)
    caplog.set_level(logging.WARNING, logger="ancf_core")
    run = simulate(scene, SolverOptions.of(scene, compiled="auto"), progress=False)
    assert run.stats["compiled"] is False
    assert "running interpreted" in caplog.text and "chmod go-w" in caplog.text
    folder.chmod(0o700)
    assert codecache.trusted(library)  # the folder's mode was the only objection


def test_a_library_owned_by_another_user_is_refused(tmp_path, monkeypatch):
    library = tmp_path / "ancf_0123.so"
    library.write_bytes(b"\x7fELF")
    library.chmod(0o755)
    codecache.digest_path(library).write_text(trust.sha256(library))
    assert codecache.distrust(library) is None
    if os.getuid() == 0:  # root may give the file away; root's own files are exempt
        os.chown(library, 12345, -1)
    else:  # a user may not: be someone else instead
        monkeypatch.setattr(os, "getuid", lambda: library.stat().st_uid + 1)
    problem = codecache.distrust(library)
    assert problem is not None and "owned by uid" in problem and "not by this user" in problem


@needs_cc  # without a compiler "auto" never touches the cache
@pytest.mark.expected_warning("a coarse shear mesh: the locking warning is right and "
                              "beside the point")
def test_ancf_cache_dir_naming_a_file_is_an_error_even_with_auto(tmp_path, monkeypatch,
                                                                  compiling):
    file = tmp_path / "not_a_folder"
    file.write_text("")
    monkeypatch.setenv("ANCF_CACHE_DIR", str(file))
    with pytest.raises(codecache.CacheFolderError, match="ANCF_CACHE_DIR .*it is a file"):
        codecache.cache_dir()
    scene = load_scene(None, overrides=BASE)
    with pytest.raises(codecache.CacheFolderError, match="ANCF_CACHE_DIR"):
        simulate(scene, SolverOptions.of(scene, compiled="auto"), progress=False)
    model = build_model(scene)
    with pytest.raises(codecache.CacheFolderError, match="ANCF_CACHE_DIR"):
        Stepper(model, SolverOptions.of(scene, compiled="auto"))


@needs_cc
@pytest.mark.expected_warning("a coarse shear mesh: the locking warning is right and "
                              "beside the point")
def test_ancf_run_with_ancf_cache_dir_naming_a_file_says_so_in_one_line(tmp_path, monkeypatch,
                                                                         capsys, compiling):
    import json

    from ancf_core.cli import main

    file = tmp_path / "not_a_folder"
    file.write_text("")
    monkeypatch.setenv("ANCF_CACHE_DIR", str(file))
    out = tmp_path / "out"
    args = [f"--set={o}" for o in BASE]
    assert main(["run", "--out", str(out), "--no-plots", *args]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("ancf: ") and "ANCF_CACHE_DIR" in ln]
    assert len(lines) == 1 and str(file) in lines[0], err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "ANCF_CACHE_DIR" in info["failure"]


def test_the_engine_key_is_the_requests_without_building_the_model():
    """A sweep compares engine_key(structure_key(scene, inputs), options) to compile once per
    library; it must be the key of the library the stepper then loads."""
    from ancf_core.model.parameters import structure_key

    for overrides in ([], ["solver.method='ggl'"], ["solver.baumgarte=20"],
                      ["fmu.inputs=['pivot_ax']"]):
        scene = load_scene(None, overrides=[*BASE, *overrides])
        options = SolverOptions.of(scene)
        model = build_model(scene)
        assert model.key == structure_key(scene, scene.fmu.inputs)
        assert engine_request(model, options).key == engine_key(model.key, options), overrides


@needs_cc
def test_shipped_folders_are_an_argument_searched_first_and_not_remembered(tmp_path, monkeypatch):
    """A library in a folder passed as ``shipped`` is loaded from there; the next call without
    it does not see that folder (no process-wide list): it finds or builds its own in the cache."""
    from ancf_core.engine.compiled import outputs_request

    ship, cache = tmp_path / "resources" / "lib", tmp_path / "cache"
    monkeypatch.setenv("ANCF_CACHE_DIR", str(ship))
    request = outputs_request(build_model(load_scene(None, overrides=BASE)))
    built = codecache.ensure(request)[0]  # "the FMU's build": compiled into its resources
    monkeypatch.setenv("ANCF_CACHE_DIR", str(cache))
    assert codecache.ensure(request, shipped=(ship,)) == [built]
    assert not list(cache.glob("ancf_*.so"))
    assert codecache.ensure(request) == [cache / built.name]
    assert codecache.load(request, shipped=[ship])[0].keys() == set(request.names)


def test_the_key_does_not_follow_numpys_version(monkeypatch):
    """An FMU's shipped libraries stay usable at an importer with another NumPy build (issue
    31: the key once held NumPy's version, and 2.3.5 against 2.4.6 recompiled for 14 s); CasADi's
    version, which writes the code, stays in it."""
    import casadi as ca
    before = codecache.library_key("structure", "role")
    monkeypatch.setattr(np, "__version__", "0.0.1")
    assert codecache.library_key("structure", "role") == before
    monkeypatch.setattr(ca, "__version__", "0.0.1")
    assert codecache.library_key("structure", "role") != before
