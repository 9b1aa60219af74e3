"""The C IDA driver's error paths (ancf_core/engine/ida_driver.c): a driver that cannot be made says
which call or argument failed, wrong-sized vectors are refused before they reach C, and a driver
source that is missing turns ``solver.compiled = "auto"`` into an interpreted run, not a crash.

Skipped without a C compiler. One small library (2 shear elements, compiled once per module
into a fresh cache) serves the driver tests.

    pin o=====o=====o tip      the default pendulum with 2 shear elements
"""

import dataclasses
import logging

import numpy as np
import pytest

from ancf_core.engine import codecache
from ancf_core.engine import stepper as stepper_module
from ancf_core.engine.backends import CompiledIda, Settings
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper, engine_request
from casadi_models.implicit import implicit_dae

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler"),
]

OVERRIDES = ["beam.elements=2", "solver.t_end=0.02", "outputs.ry_norm_at=[]"]


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """(library path, model, DAE, IDA settings) of the default index-1 engine."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ANCF_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        model = build_model(load_scene(None, overrides=OVERRIDES))
        options = SolverOptions.of(model.scene)
        library = codecache.ensure(engine_request(model, options))[0]
        dae = implicit_dae(model.system, options.method, options.index1_baumgarte)
        yield str(library), model, dae, Settings.of(options, dae)


def _driver(engine, n_p=None, **changes):
    library, model, dae, settings = engine
    n_p = model.system.u.numel() if n_p is None else n_p
    return CompiledIda(library, dataclasses.replace(settings, **changes), dae.size, n_p)


@pytest.mark.parametrize("changes, named", [
    (dict(max_order=0), "IDASetMaxOrd(d->mem, maxord) returned SUNDIALS flag -22"),
    (dict(max_order=6), "IDASetMaxOrd"),  # above IDA's 5, fixed when IDAInit allocated
    (dict(rtol=-1.0), "IDASVtolerances(d->mem, rtol, d->atol) returned SUNDIALS flag -22"),
    (dict(band=(50, 2)), "band (50 lower, 2 upper): each must lie in 0 ..."),  # wider than n
    # a diagonal band cannot hold the Newton matrix
    (dict(band=(0, 0)), "outside the band (0 lower, 0 upper)"),
])
def test_a_driver_that_cannot_be_made_names_the_failing_call(engine, changes, named):
    with pytest.raises(RuntimeError, match="could not be created") as err:
        _driver(engine, **changes)
    assert named in str(err.value)


def test_a_parameter_count_other_than_the_library_s_is_refused(engine):
    with pytest.raises(RuntimeError, match="the library's model has .* parameters, the driver "
                                           "was given 99"):
        _driver(engine, n_p=99)


def test_a_good_driver_is_made_and_refuses_wrong_sized_vectors(engine):
    _, model, dae, _ = engine
    driver = _driver(engine)
    n_p = model.system.u.numel()
    driver.set_p(np.zeros(n_p))  # the right length: accepted
    for wrong in (n_p - 1, n_p + 1):
        with pytest.raises(ValueError, match=f"parameter vector u: {wrong} values, the compiled "
                                             f"model expects {n_p}"):
            driver.set_p(np.zeros(wrong))
    with pytest.raises(ValueError, match="initial state"):
        driver.init(0.0, np.zeros(dae.size - 1), np.zeros(dae.size))


@pytest.fixture
def missing_driver(tmp_path, monkeypatch):
    """A fresh cache (the engine's library must be compiled) and a driver source that is gone."""
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    missing = tmp_path / "gone" / "ida_driver.c"
    monkeypatch.setattr(stepper_module, "DRIVER", missing)
    return build_model(load_scene(None, overrides=OVERRIDES)), missing


@pytest.mark.expected_warning("the fallback to interpreted code under test")
def test_a_missing_driver_source_with_auto_runs_interpreted_with_a_warning(missing_driver,
                                                                          caplog):
    model, missing = missing_driver
    caplog.set_level(logging.WARNING, logger="ancf_core")
    stepper = Stepper(model, SolverOptions.of(model.scene, compiled="auto"))
    assert not stepper.compiled
    assert str(missing) in caplog.text and "running interpreted" in caplog.text
    stepper.step(0.01)
    assert stepper.t == pytest.approx(0.01)


def test_a_missing_driver_source_with_compiled_true_is_a_compile_error(missing_driver):
    model, missing = missing_driver
    with pytest.raises(codecache.CompileError, match="cannot be read") as err:
        Stepper(model, SolverOptions.of(model.scene, compiled=True))
    assert str(missing) in str(err.value)


@pytest.mark.expected_warning("the fallback to interpreted code under test")
def test_no_usable_sundials_turns_simulate_with_auto_into_an_interpreted_run(tmp_path,
                                                                            monkeypatch, caplog):
    """simulate asks for the engine's library (which links SUNDIALS) before it integrates: a
    SUNDIALS it cannot use is a warning and an interpreted run there too, not an exception."""
    from ancf_core.run import simulation
    from ancf_core.engine.sundials import SundialsError

    def unusable():
        raise SundialsError("scikit-sundae's libsundials_ida not found (test)")

    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    monkeypatch.setattr(stepper_module, "sundials_libraries", unusable)
    monkeypatch.setattr(stepper_module, "check_abi", unusable)
    caplog.set_level(logging.WARNING, logger="ancf_core")
    scene = load_scene(None, overrides=[*OVERRIDES, "solver.t_end=0.01", "solver.compiled='auto'"])
    result = simulation.simulate(scene, progress=False)
    assert not result.stats["compiled"] and "libsundials_ida not found" in caplog.text


def test_fmu_build_with_a_cache_dir_that_is_a_file_is_an_error(tmp_path, monkeypatch):
    """The user named the folder: the FMU is not built without its libraries behind their back."""
    pytest.importorskip("pythonfmu")
    from fmu.build import build_fmu

    not_a_folder = tmp_path / "cache"
    not_a_folder.write_text("a file")
    monkeypatch.setenv("ANCF_CACHE_DIR", str(not_a_folder))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    out = tmp_path / "beam.fmu"
    with pytest.raises(codecache.CacheFolderError, match="ANCF_CACHE_DIR"):
        build_fmu(None, out, overrides=OVERRIDES)
    assert not out.exists()
