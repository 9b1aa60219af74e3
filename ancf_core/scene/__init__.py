"""Scenes as data: the dataclasses of a scene, its schema and validation, TOML in and out, overrides,
messages, the embedded scenes.

May import: casadi_models.

``ancf_core.scene.load_scene`` and the other names of :mod:`ancf_core.scene.spec` are re-exported
here: the public paths the README and the examples use.
"""

from ancf_core.scene.spec import (  # noqa: F401
    BeamSpec,
    DEFAULT_SCENE,
    FmuSpec,
    GravitySpec,
    InputSignal,
    JointSpec,
    LoadSpec,
    MaterialSpec,
    OutputSpec,
    Scene,
    SceneError,
    SolverSpec,
    apply_overrides,
    default_scene,
    dump_scene,
    equivalent_rectangle,
    load_scene,
    load_scene_mapping,
    node_index,
    parse_scene,
    scene_to_mapping,
)
