"""The FMI 2.0 co-simulation FMU of an ancf-beam scene (pythonfmu), and fmpy helpers.

Imports ancf_core's rooms below it; only ``ancf_core.cli`` imports fmu (lazily, for ``ancf fmu``):
the direction docs/architecture.md draws and pyproject's import-linter contract checks.
"""

import sys

if sys.version_info < (3, 11):  # pyproject's requires-python, for anyone running from source
    raise ImportError(f"ancf-beam requires Python >= 3.11, this is "
                      f"{sys.version_info.major}.{sys.version_info.minor}")
