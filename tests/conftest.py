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
