"""The mathematics of the planar ANCF beam, written once in CasADi.

Elements (:mod:`casadi_models.elements`), assembly (:mod:`casadi_models.beam`), constraints
(:mod:`casadi_models.constraints`) and the index-reduced DAE (:mod:`casadi_models.dae`). This
package knows nothing of files, scenes or FMUs; it imports casadi, numpy and scipy only.
"""

from casadi_models.beam import BeamModel, build_beam
from casadi_models.elements import CABLE, ELEMENTS, SHEAR, ElementType, element_type
from casadi_models.material import LAWS, Material, lame_parameters
from casadi_models.mesh import Mesh
from casadi_models.section import Section

__all__ = [
    "BeamModel", "build_beam", "CABLE", "SHEAR", "ELEMENTS", "ElementType", "element_type",
    "LAWS", "Material", "lame_parameters", "Mesh", "Section",
]
