"""The README's commands and snippet run as written (its "Use" section), with the installed `ancf`.

Each `ancf` command runs as a subprocess of the installed console script
(``Path(sys.executable).parent / "ancf"``) in a temporary folder outside the checkout, so that
what runs is the installed package as a user has it, not the source tree (tests/conftest.py
refuses a session that imports the source tree). Scene paths are rewritten to the checkout's
``examples/``. The long ones are cut short with one more ``--set solver.t_end=...`` (a later
override wins) or ``--steps 2`` for statics: what is checked is that each command line is valid
and runs, not the physics (tests/integration does that).

Parse-only, checked against the CLI's parser (or, for ``python`` lines, that the script exists):
the slider-crank run and the example scripts. Running them here would repeat, at the full
length the README shows (20-50 s each), what tests/integration/test_slider_crank.py,
tests/test_examples.py and tests/test_ocp.py already run and check physically.
The Python snippet runs as ``python -c`` from the temporary folder.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from ancf_core.cli import _parser

REPO = Path(__file__).resolve().parents[1]
ANCF = Path(sys.executable).parent / "ancf"  # the installed console script of this interpreter
README = (REPO / "README.md").read_text()
USE = README[README.index("## Use"):README.index("## Documentation")]
BLOCKS = re.findall(r"```(\w*)\n(.*?)```", USE, flags=re.S)
COMMANDS = [shlex.split(line.split("#")[0]) for lang, block in BLOCKS if not lang
            for line in block.splitlines() if line.strip()]
SNIPPET = next(block for lang, block in BLOCKS if lang == "python")
SHORT = {"run": ["--set", "solver.t_end=0.05"], "static": ["--steps", "2"]}
PARSE_ONLY = ("slider_crank", "ocp_flexible_arm")
TIMEOUT = 600  # s: a hang, not a slow machine: the longest command here (identify) takes ~5 s


def run_installed(argv, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``argv`` from ``cwd``; fails the test with the command's stderr tail if it fails."""
    assert REPO not in cwd.resolve().parents, f"{cwd} is inside the checkout {REPO}"
    done = subprocess.run([str(a) for a in argv], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert done.returncode == 0, f"{shlex.join(map(str, argv))}:\n{done.stderr[-3000:]}"
    return done


def test_the_installed_ancf_is_this_interpreters():
    assert ANCF.is_file() and os.access(ANCF, os.X_OK), f"no console script {ANCF}"


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(c[:3]) for c in COMMANDS])
def test_readme_command_runs(argv, tmp_path):
    argv = [str(REPO / a) if a.startswith("examples/") else a for a in argv]
    if argv[0] == "python" or any(name in " ".join(argv) for name in PARSE_ONLY):
        if argv[0] == "ancf":
            _parser().parse_args(argv[1:])
        else:
            assert Path(argv[1]).exists(), argv
        return
    assert argv[0] == "ancf"
    extra = SHORT.get(argv[1], [])
    if argv[1] == "run":
        extra = ["--no-plots", *extra]
    run_installed([ANCF, *argv[1:], *extra], tmp_path)


def test_readme_snippet_runs(tmp_path):
    done = run_installed([sys.executable, "-c", SNIPPET], tmp_path)
    tip_x, energy_range = map(float, done.stdout.split())
    assert -1.2 < tip_x < 0.0 and energy_range >= 0.0
