"""A straight mesh of two-node elements with shared nodal coordinates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casadi_models.vocabulary import node_index
from casadi_models.elements import ElementType


@dataclass(frozen=True)
class Mesh:
    """``n_elements`` equal elements on a straight line from ``origin`` at ``angle``.

    Node i (0 <= i <= n_elements) owns global coordinates ``[i p, (i + 1) p)`` with p the
    coordinates per node; element k joins nodes k and k + 1.

    Attributes
    ----------
    element : ElementType
        The element type of every element.
    n_elements : int
        Number of elements (>= 1).
    length : float
        Beam length (m).
    angle : float
        Direction of the beam axis from +x, counter-clockwise (rad).
    origin : tuple of float
        Position of the root node (m).
    """

    element: ElementType
    n_elements: int
    length: float
    angle: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not (isinstance(self.n_elements, (int, np.integer)) and self.n_elements >= 1):
            raise ValueError(f"n_elements={self.n_elements!r} must be an integer >= 1")
        if not self.length > 0:
            raise ValueError(f"length={self.length!r} must be > 0")

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return self.n_elements + 1

    @property
    def n_coords(self) -> int:
        """Number of global nodal coordinates."""
        return self.n_nodes * self.element.coords_per_node

    @property
    def element_length(self) -> float:
        """Length of one element (m)."""
        return self.length / self.n_elements

    def node_index(self, at) -> int:
        """Index of the node named by ``at``: ``"root"``, ``"tip"`` or an integer in [0, n_nodes)
        (:func:`casadi_models.vocabulary.node_index`)."""
        return node_index(at, self.n_elements)

    def node_dofs(self, node) -> np.ndarray:
        """Global indices of the coordinates of ``node`` (a name or an index)."""
        p = self.element.coords_per_node
        i = self.node_index(node)
        return np.arange(i * p, (i + 1) * p)

    def element_dofs(self) -> np.ndarray:
        """(n_elements, n_coords_per_element) array: element k's global coordinate indices."""
        p = self.element.coords_per_node
        return np.array([np.arange(k * p, (k + 2) * p) for k in range(self.n_elements)])

    def node_positions(self) -> np.ndarray:
        """(n_nodes, 2) reference node positions (m)."""
        s = np.linspace(0.0, self.length, self.n_nodes)
        d = np.array([np.cos(self.angle), np.sin(self.angle)])
        return np.asarray(self.origin, float) + s[:, None] * d

    def reference_coordinates(self) -> np.ndarray:
        """Global nodal coordinates e0 of the straight, stress-free reference configuration."""
        return np.concatenate(
            [self.element.reference_nodal(p, self.angle) for p in self.node_positions()]
        )

    def locate(self, s: float) -> tuple[int, float]:
        """Element index and local x (m) of the point at arc length ``s`` (m) from the root."""
        if not 0.0 <= s <= self.length:
            raise ValueError(f"arc length s={s!r} lies outside [0, {self.length}]")
        k = min(int(s // self.element_length), self.n_elements - 1)
        return k, s - k * self.element_length
