"""The SUNDIALS build check of the compiled IDA driver: ``ida_driver.c`` declares SUNDIALS 7's
functions by hand (32-bit indices, double reals), so a library of another build must never be
called; with ``solver.compiled = "auto"`` the run goes interpreted with a warning instead."""

import logging

import pytest

from ancf_core.engine import codecache
from ancf_core.engine import sundials
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.engine.sundials import SundialsAbi

BASE = ["beam.elements=2", "solver.t_end=0.02", "outputs.ry_norm_at=[]"]


def test_the_build_the_driver_is_written_for_passes():
    assert SundialsAbi("7.9.0", 7, 32, 8).problem() is None
    assert SundialsAbi("7.0.0", 7, 32, 8).problem() is None  # any 7.x: one major, one ABI


@pytest.mark.parametrize("abi, named", [
    (SundialsAbi("6.7.0", 6, None, None), "SUNDIALS 6.7.0"),  # SUNContext_Create without SUNComm
    (SundialsAbi("8.0.0", 8, None, None), "SUNDIALS 8.0.0"),
    (SundialsAbi("7.9.0", 7, 64, 8), "64-bit indices"),  # every sunindextype argument shifts
    (SundialsAbi("7.9.0", 7, None, 8), "?-bit indices"),  # a probe that could not tell
    (SundialsAbi("7.9.0", 7, 32, None), "?-bit reals"),  # single precision reads 1.0 wrong
])
def test_any_other_build_is_refused_naming_what_was_found(abi, named):
    problem = abi.problem()
    assert problem is not None and named in problem
    assert "SUNDIALS 7.x, 32-bit indices, 64-bit reals" in problem  # and what is needed
    assert "ida_driver.c" in problem


def test_the_probe_reads_the_installed_libraries():
    """scikit-sundae >= 1.2 ships SUNDIALS 7 with int indices and double reals (its
    py_config.pxi); the probe must find the same by asking the loaded libraries."""
    import sksundae

    abi = sundials.sundials_abi()
    assert abi.version.split("-")[0] == sksundae.SUNDIALS_VERSION
    assert (abi.major, abi.index_bits, abi.real_bytes) == (7, 32, 8)
    assert sundials.check_abi() == abi


@pytest.fixture
def foreign_sundials(monkeypatch):
    """The compiled path is on, and the loaded SUNDIALS claims 64-bit indices."""
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    monkeypatch.setattr(sundials, "sundials_abi", lambda: SundialsAbi("7.9.0", 7, 64, 8))
    return build_model(load_scene(None, overrides=BASE))


@pytest.mark.skipif(codecache.compiler() is None, reason="'auto' is interpreted without a compiler")
@pytest.mark.expected_warning("the fallback to interpreted code under test")
def test_auto_runs_interpreted_with_a_warning_on_another_build(foreign_sundials, caplog):
    caplog.set_level(logging.WARNING, logger="ancf_core")
    options = SolverOptions.of(foreign_sundials.scene, compiled="auto")
    stepper = Stepper(foreign_sundials, options)
    assert not stepper.compiled
    assert "64-bit indices" in caplog.text and "running interpreted" in caplog.text
    stepper.step(0.01)  # and the interpreted engine runs
    assert stepper.t == pytest.approx(0.01)


def test_compiled_true_is_an_error_on_another_build(foreign_sundials):
    options = SolverOptions.of(foreign_sundials.scene, compiled=True)
    with pytest.raises(codecache.CompileError, match="64-bit indices"):
        Stepper(foreign_sundials, options)
