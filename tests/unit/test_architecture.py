"""The layout's rules (docs/architecture.md): the rooms import only downwards (import-linter's
contract in pyproject.toml, on the installed packages) and no module outgrows a reading."""

from pathlib import Path

import pytest

import ancf_core
import casadi_models
import fmu

REPO = Path(__file__).resolve().parents[2]
MAX_LINES = 400  # a module one reads in a sitting; beyond, it holds more than one idea


def test_the_rooms_import_only_downwards():
    pytest.importorskip("importlinter")
    from importlinter import cli

    # 0: every contract kept; the report (which import breaks which layer) goes to stdout
    assert cli.lint_imports(config_filename=str(REPO / "pyproject.toml"),
                            no_cache=True) == 0


@pytest.mark.parametrize("package", [casadi_models, ancf_core, fmu], ids=lambda p: p.__name__)
def test_no_module_is_longer_than_a_reading(package):
    root = Path(package.__file__).parent
    long = {str(p.relative_to(root.parent)): n for p in sorted(root.rglob("*.py"))
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"
