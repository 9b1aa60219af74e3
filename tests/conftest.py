"""Test-session settings shared by every test folder.

``solver.compiled = "auto"`` compiles each new model structure with the C compiler (0.5-3 s per
structure, cached): the suite builds hundreds of structures, most only once, so compiling them
would cost more than it saves. The suite runs them interpreted; the compiled path is tested
explicitly (``compiled=True``) in tests/integration/test_compiled.py and tests/unit/test_codecache.py,
against a fresh cache folder of this session, so that a first compile is what CI exercises.

The suite tests the installed package, not the source tree: a session that would import
``casadi_models``, ``ancf_core`` or ``fmu`` from the repository checkout stops before collecting
(:func:`pytest_configure`), unless ``ANCF_ALLOW_SOURCE_TREE=1`` (an editable install, a
developer's choice). ``python -m pytest`` puts the current folder on ``sys.path`` and so imports
the checkout; ``.venv/bin/pytest`` (the README's command) does not.
"""

import importlib.util
import os
import tempfile
from pathlib import Path

os.environ["ANCF_DISABLE_COMPILE"] = "1"  # before any import of ancf_core: subprocesses inherit it
os.environ["ANCF_CACHE_DIR"] = tempfile.mkdtemp(prefix="ancf_test_cache_")


FOLDER_MARKERS = ("unit", "integration", "regression", "fmu")
CHECKOUT = Path(__file__).resolve().parents[1]
PACKAGES = ("casadi_models", "ancf_core", "fmu")


def package_problems() -> tuple[list[str], list[str]]:
    """(unusable, from_checkout) for :data:`PACKAGES`: those that would import as no regular
    package (missing, or shadowed by a same-named folder such as tests/fmu, which pytest's
    sys.path entry for tests/ makes a namespace package that wins over an editable install's
    finder), and those that would import from the checkout itself. ``find_spec`` locates a
    package without running it (or returns the one already imported)."""
    unusable, from_checkout = [], []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:  # a namespace package has no origin
            where = list(spec.submodule_search_locations) if spec else "nowhere"
            unusable.append(f"{name} (found: {where})")
        elif Path(spec.origin).resolve().parent == CHECKOUT / name:
            from_checkout.append(f"{name} from {CHECKOUT / name}")
    return unusable, from_checkout


def pytest_configure(config):
    """Stop the session at start if it would not test the installed package."""
    import pytest

    unusable, from_checkout = package_problems()
    if unusable:
        raise pytest.UsageError(
            f"the tests cannot import the package(s) {'; '.join(unusable)}: install the project "
            f"(pip install \".[test]\"); with an editable install run the tests from the checkout "
            f"as ANCF_ALLOW_SOURCE_TREE=1 .venv/bin/python -m pytest")
    if from_checkout and os.environ.get("ANCF_ALLOW_SOURCE_TREE") != "1":
        raise pytest.UsageError(
            f"the tests would import {', '.join(from_checkout)}, the repository checkout, not "
            f"the installed package: install it (pip install \".[test]\", not -e) and run "
            f".venv/bin/pytest (python -m pytest puts the current folder on sys.path); with an "
            f"editable install set ANCF_ALLOW_SOURCE_TREE=1")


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


# The 2-element cable arm of issue 32's task (examples/scenes/flexible_arm_cable.toml), shared by
# the OCP tests of several folders; imports inside, so that collecting other tests stays light.
import pytest  # noqa: E402


@pytest.fixture(scope="session")
def cable_arm():
    """The scene: the cable arm with 2 elements."""
    from ancf_core.scene import load_scene

    return load_scene(CHECKOUT / "examples" / "scenes" / "flexible_arm_cable.toml",
                      overrides=["beam.elements=2"])


@pytest.fixture(scope="session")
def cable_arm_polar(cable_arm):
    """Its OCP model in polar coordinates (explicit form)."""
    from ancf_core.ocp import ocp_model

    return ocp_model(cable_arm, coordinates="polar")
