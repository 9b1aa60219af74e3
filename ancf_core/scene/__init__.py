"""Scenes as data: the dataclasses of a scene, its schema and validation, the names of its inputs
and outputs, TOML in and out, overrides, messages, the embedded scenes.

May import: casadi_models.

``ancf_core.scene.load_scene`` and the other names below are re-exported here from
:mod:`ancf_core.scene.spec` (the dataclasses), :mod:`ancf_core.scene.load` (reading) and
:mod:`ancf_core.scene.dump` (writing): the public paths the README and the examples use.
"""

from ancf_core.scene.dump import dump_scene, scene_to_mapping
from ancf_core.scene.load import (
    DEFAULT_SCENE,
    apply_overrides,
    default_scene,
    load_scene,
    load_scene_mapping,
    parse_scene,
)
from ancf_core.scene.spec import (
    BeamSpec,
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
    equivalent_rectangle,
    node_index,
)

__all__ = [
    "BeamSpec", "DEFAULT_SCENE", "FmuSpec", "GravitySpec", "InputSignal", "JointSpec", "LoadSpec",
    "MaterialSpec", "OutputSpec", "Scene", "SceneError", "SolverSpec", "apply_overrides",
    "default_scene", "dump_scene", "equivalent_rectangle", "load_scene", "load_scene_mapping",
    "node_index", "parse_scene", "scene_to_mapping",
]
