"""The README's commands and snippet run as written (its "Use" section).

The `ancf` commands run through the CLI's own `main` in a temporary folder, the long ones cut
short with one more `--set solver.t_end=...` (a later override wins): what is checked is that
each command line is valid and runs, not the physics (tests/integration does that). The OCP
example and the slider-crank run are covered by tests/test_examples.py and
tests/integration/test_slider_crank.py; their lines are checked to parse only.
"""

import re
import shlex
from pathlib import Path

import pytest

from ancf_core.cli import _parser, main

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
USE = README[README.index("## Use"):README.index("## Documentation")]
BLOCKS = re.findall(r"```(\w*)\n(.*?)```", USE, flags=re.S)
COMMANDS = [shlex.split(line.split("#")[0]) for lang, block in BLOCKS if not lang
            for line in block.splitlines() if line.strip()]
SNIPPET = next(block for lang, block in BLOCKS if lang == "python")
SHORT = {"run": ["--set", "solver.t_end=0.05"], "static": ["--steps", "2"]}
PARSE_ONLY = ("slider_crank", "ocp_flexible_arm")


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(c[:3]) for c in COMMANDS])
def test_readme_command_runs(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for i, arg in enumerate(argv):  # scene paths are relative to the repository
        if arg.startswith("examples/"):
            argv[i] = str(REPO / arg)
    if argv[0] == "python" or any(name in " ".join(argv) for name in PARSE_ONLY):
        if argv[0] == "ancf":
            _parser().parse_args(argv[1:])
        else:
            assert Path(argv[1]).exists(), argv
        return
    assert argv[0] == "ancf"
    extra = SHORT.get(argv[1], [])
    assert main([*argv[1:], "--no-plots", *extra] if argv[1] == "run" else [*argv[1:], *extra]) == 0


def test_readme_snippet_runs(capsys):
    exec(compile(SNIPPET, "README.md", "exec"), {})
    tip_x, energy_range = map(float, capsys.readouterr().out.split())
    assert -1.2 < tip_x < 0.0 and energy_range >= 0.0
