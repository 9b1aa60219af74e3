"""The ancf-beam solver core, in rooms (docs/architecture.md): scene, model, engine (SUNDIALS
IDA/CVODE and the one-step integrators), run, studies, control; the CLI on top."""

import sys

if sys.version_info < (3, 11):  # pyproject's requires-python, for anyone running from source
    raise ImportError(f"ancf-beam requires Python >= 3.11, this is "
                      f"{sys.version_info.major}.{sys.version_info.minor}")

__version__ = "0.1.0"

# Lazy, so that `import ancf_core` (the CLI, the FMU's start-up) does not build CasADi machinery
# it may not need.
_PUBLIC = {"ocp_model": "ancf_core.control.ocp", "simulate": "ancf_core.simulation",
           "load_scene": "ancf_core.scene", "solve_static": "ancf_core.run.statics"}
# not rest_to_rest: ancf_core.rest_to_rest is the public module of that name, and an imported
# submodule is an attribute of its package, which would shadow the function here


def __getattr__(name):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'ancf_core' has no attribute {name!r}")
