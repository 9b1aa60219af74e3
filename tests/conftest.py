"""Test-session settings shared by every test folder.

``solver.compiled = "auto"`` compiles each new model structure with the C compiler (0.5-3 s per
structure, cached): the suite builds hundreds of structures, most only once, so compiling them
would cost more than it saves. The suite runs them interpreted; the compiled path is tested
explicitly (``compiled=True``) in tests/integration/test_compiled.py and tests/unit/test_codecache.py,
against a fresh cache folder of this session, so that a first compile is what CI exercises.
"""

import os
import tempfile

os.environ["ANCF_DISABLE_COMPILE"] = "1"  # before any import of ancf_core: subprocesses inherit it
os.environ["ANCF_CACHE_DIR"] = tempfile.mkdtemp(prefix="ancf_test_cache_")


FOLDER_MARKERS = ("unit", "integration", "regression", "fmu")


def pytest_collection_modifyitems(config, items):
    """Markers from folders: tests/unit/... is ``unit`` and so on; the examples and the README
    at tests/ are ``examples``. ``-m unit`` then selects the whole folder."""
    from pathlib import Path

    import pytest

    for item in items:
        folder = Path(str(item.fspath)).parent.name
        item.add_marker(getattr(pytest.mark, folder if folder in FOLDER_MARKERS else "examples"))


import logging  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def project_warnings_are_errors(request, caplog):
    """A warning the project logs (``ancf_core`` loggers: locking, energy drift, failure cycle,
    strain range, fallbacks) fails the test, unless the test says it expects one with
    ``@pytest.mark.expected_warning("why")``: a warning nobody reads in a test is a result
    nobody should trust. Python warnings of the project's own modules are errors too
    (``filterwarnings`` in pyproject.toml)."""
    caplog.set_level(logging.WARNING, logger="ancf_core")
    yield
    if request.node.get_closest_marker("expected_warning"):
        return
    ours = [r for r in caplog.get_records("call") + caplog.get_records("setup")
            if r.name.startswith("ancf_core") and r.levelno >= logging.WARNING]
    if ours:
        pytest.fail("the project warned: " + " | ".join(r.getMessage()[:300] for r in ours),
                    pytrace=False)
