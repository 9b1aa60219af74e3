"""The layout's rules (docs/architecture.md): the rooms import only downwards (import-linter's
contract in pyproject.toml, on the installed packages), no module outgrows a reading, and
docs/architecture.md names every module of the three packages and no other."""

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import ancf_core
import casadi_models
import fmu

REPO = Path(__file__).resolve().parents[2]
MAX_LINES = 400  # a module one reads in a sitting; beyond, it holds more than one idea
PACKAGES = (casadi_models, ancf_core, fmu)
DOC = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
DOTTED = r"(?:casadi_models|ancf_core|fmu)(?:\.\w+)*"


def test_the_rooms_import_only_downwards(tmp_path):
    """lint-imports as a subprocess: in-process, its logging.config.dictConfig disables every
    logger that exists (the project's too), and the later tests' caplog would see nothing. Run
    from a folder outside the checkout (it puts its working folder on sys.path), so it reads
    the installed packages."""
    pytest.importorskip("importlinter")
    lint = Path(sys.executable).parent / "lint-imports"
    done = subprocess.run([str(lint), "--no-cache", str(REPO / "pyproject.toml")], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    # 0: every contract kept; otherwise the report names each import that breaks a layer
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "Contracts: 1 kept, 0 broken." in done.stdout


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.__name__)
def test_no_module_is_longer_than_a_reading(package):
    root = Path(package.__file__).parent
    long = {str(p.relative_to(root.parent)): n for p in sorted(root.rglob("*.py"))
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def modules() -> set[str]:
    """Every module of the installed packages as a dotted name, a package by its own name."""
    names = set()
    for package in PACKAGES:
        root = Path(package.__file__).parent
        for path in root.rglob("*.py"):
            parts = path.relative_to(root.parent).with_suffix("").parts
            names.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def listed() -> list[str]:
    """The modules docs/architecture.md lists: the name opening each bullet of its "Modules"."""
    section = DOC.split("\n## Modules\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"^- `({DOTTED})`", section, flags=re.M)


def test_the_architecture_names_every_module_once():
    names = listed()
    missing = sorted(modules() - set(names))
    assert not missing, f"modules not named in docs/architecture.md, 'Modules': {missing}"
    twice = sorted({n for n in names if names.count(n) > 1})
    assert not twice, f"named more than once in docs/architecture.md, 'Modules': {twice}"


def test_the_architecture_names_no_module_that_does_not_exist():
    present = modules()
    unknown = sorted(set(listed()) - present)
    assert not unknown, f"docs/architecture.md, 'Modules', lists what is no module: {unknown}"
    # anywhere in the text: a dotted name is a module or an attribute of one
    # (`ancf_core.run.statics.solve_static`), a path is a file of the checkout
    wrong = []
    for name in sorted(set(re.findall(rf"`({DOTTED})", DOC))):
        parts = name.split(".")
        k = max(i for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in present)
        obj = importlib.import_module(".".join(parts[:k]))
        for attribute in parts[k:]:
            if not hasattr(obj, attribute):
                wrong.append(name)
                break
            obj = getattr(obj, attribute)
    paths = set(re.findall(r"`((?:casadi_models|ancf_core|fmu)/[\w/.]+)`", DOC))
    wrong += sorted(p for p in paths if not (REPO / p).exists())
    assert not wrong, f"docs/architecture.md names what does not exist: {wrong}"
