"""The names a scene chooses from, declared once: elements, material laws, DAE forms, joints,
loads. Plain tuples without casadi, so that reading a scene does not import it; the modules that
implement each name check against these (tests/unit/test_scene.py)."""

ELEMENT_NAMES = ("shear", "cable")
"""Element types (:mod:`casadi_models.elements`)."""
LAWS = ("svk", "paper", "svk_split")
"""Material laws (:mod:`casadi_models.material`)."""
FORMS = ("index1", "ggl", "eliminate")
"""DAE forms (``solver.method``; :mod:`casadi_models.dae`, :mod:`casadi_models.implicit`)."""
JOINT_KINDS = ("pin", "clamp", "crank", "slider")
"""Joints (:mod:`casadi_models.constraints`)."""
LOAD_KINDS = ("force", "moment")
"""Loads on a node: a force [Fx, Fy] (N) or a moment M (N m)."""
