"""Planar ANCF beam elements.

Each element module declares its facts (coordinates per node, their names) and its shape
matrix; :class:`ElementType` turns them into the numeric and symbolic pieces the assembly needs.
"""

from casadi_models.elements.base import ElementType
from casadi_models.elements.cable import CABLE
from casadi_models.elements.shear import SHEAR
from casadi_models.elements.shear_locking_free import SHEAR_LOCKING_FREE

ELEMENTS = {element.name: element for element in (SHEAR, CABLE, SHEAR_LOCKING_FREE)}


def element_type(name: str) -> ElementType:
    """The element type registered under ``name``
    (:data:`casadi_models.vocabulary.ELEMENT_NAMES`)."""
    try:
        return ELEMENTS[name]
    except KeyError:
        raise ValueError(f"element={name!r} is not one of {sorted(ELEMENTS)}") from None


__all__ = ["ElementType", "SHEAR", "CABLE", "SHEAR_LOCKING_FREE", "ELEMENTS", "element_type"]
