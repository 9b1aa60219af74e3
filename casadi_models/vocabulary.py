"""The names a scene chooses from, declared once: elements, material laws, DAE forms, joints,
loads. Plain tuples without casadi, so that reading a scene does not import it; the modules that
implement each name check against these (tests/unit/test_scene.py)."""

import numbers

ELEMENT_NAMES = ("shear", "cable", "shear_locking_free")
"""Element types (:mod:`casadi_models.elements`)."""
_SHEAR_COORDS = ("r1", "r2", "r1_x", "r2_x", "r1_y", "r2_y")
COORD_NAMES = {"shear": _SHEAR_COORDS, "cable": _SHEAR_COORDS[:4],
               "shear_locking_free": _SHEAR_COORDS}
"""Names of one node's coordinates per element type (position r, its slopes r_x and, for the
shear-deformable elements, r_y): declared here, read by the elements, so that the size checks
made before any model is built need no casadi."""
COORDS_PER_NODE = {name: len(names) for name, names in COORD_NAMES.items()}
"""Nodal coordinates per node of each element type (``ElementType.coords_per_node``)."""
LAWS = ("svk", "paper", "svk_split")
"""Material laws (:mod:`casadi_models.material`)."""
FORMS = ("index1", "ggl", "eliminate")
"""DAE forms (``solver.method``; :mod:`casadi_models.dae`, :mod:`casadi_models.implicit`)."""
INTEGRATORS = ("ida", "bathe", "generalized_alpha")
"""Time integrators (``solver.integrator``; :mod:`ancf_core.engine`): ``"ida"`` SUNDIALS'
variable-order BDF (IDA, CVODE for the ``"eliminate"`` form), ``"bathe"`` Bathe's composite
scheme (a trapezoidal and a three-point backward-difference half step, TR-BDF2: L-stable, second
order), ``"generalized_alpha"`` Chung & Hulbert's (1993). Declared here beside the DAE forms so
that every choice of a scene has one list, although the engine, not this package, implements
them."""
JOINT_KINDS = ("pin", "clamp", "crank", "slider")
"""Joints (:mod:`casadi_models.constraints`)."""
LOAD_KINDS = ("force", "moment")
"""Loads on a node: a force [Fx, Fy] (N) or a moment M (N m)."""
NODE_NAMES = ("root", "tip")
"""Node names: ``"root"`` is node 0, ``"tip"`` the last node."""


def node_index(at, elements: int) -> int:
    """Index 0..elements of the node ``at`` (a name of :data:`NODE_NAMES` or an integer index)
    of a mesh of ``elements`` elements; ValueError when there is no such node. The one resolver
    of node names: the scene, its checks and the mesh all ask it."""
    if isinstance(at, str) and at in NODE_NAMES:
        return 0 if at == "root" else elements
    if isinstance(at, numbers.Integral) and not isinstance(at, bool) and 0 <= at <= elements:
        return int(at)
    raise ValueError(f"node {at!r} does not exist: use 'root', 'tip' or an index in "
                     f"[0, {elements}]")
