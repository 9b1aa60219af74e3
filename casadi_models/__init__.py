"""The mathematics of the planar ANCF beam, written once in CasADi.

Elements (:mod:`casadi_models.elements`), assembly (:mod:`casadi_models.beam`), constraints
(:mod:`casadi_models.constraints`) and the index-reduced DAE (:mod:`casadi_models.dae`). This
package knows nothing of files, scenes or FMUs; it imports casadi and numpy only. The names a
scene chooses from are in :mod:`casadi_models.vocabulary`, which imports nothing: the public
names below are loaded lazily, so that reading the vocabulary does not import casadi.
"""

import sys

if sys.version_info < (3, 11):  # pyproject's requires-python, for anyone running from source
    raise ImportError(f"ancf-beam requires Python >= 3.11, this is "
                      f"{sys.version_info.major}.{sys.version_info.minor}")

_PUBLIC = {
    "BeamModel": "casadi_models.beam", "build_beam": "casadi_models.beam",
    "CABLE": "casadi_models.elements", "SHEAR": "casadi_models.elements",
    "SHEAR_LOCKING_FREE": "casadi_models.elements",
    "ELEMENTS": "casadi_models.elements", "ElementType": "casadi_models.elements",
    "element_type": "casadi_models.elements", "LAWS": "casadi_models.material",
    "Material": "casadi_models.material", "lame_parameters": "casadi_models.material",
    "Mesh": "casadi_models.mesh", "Section": "casadi_models.section",
}
__all__ = list(_PUBLIC)


def __getattr__(name):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'casadi_models' has no attribute {name!r}")
