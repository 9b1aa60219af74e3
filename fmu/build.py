"""Build the FMU of a scene: pythonfmu packs the slave, the project's own code and the scene;
the model description is then completed with units and initial unknowns (pythonfmu 0.7 writes
neither, and fmpy's validation requires the latter)."""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import ancf_core
import casadi_models
from ancf_core.scene import dump_scene, load_scene

SLAVE = Path(__file__).with_name("ancf_beam_fmu.py")
REQUIREMENTS = "casadi>=3.8.2\nnumpy>=1.26\nscipy>=1.11\ntqdm>=4.66\n"
"""What the importing Python needs (pythonfmu bundles no interpreter): see docs/fmu.md."""

# FMI 2.0 base-unit exponents of the units the variables use
BASE_UNITS = {
    "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"},
    "s": {"s": "1"}, "N": {"kg": "1", "m": "1", "s": "-2"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"}, "J": {"kg": "1", "m": "2", "s": "-2"},
    "Pa": {"kg": "1", "m": "-1", "s": "-2"}, "kg/m3": {"kg": "1", "m": "-3"}, "1": {},
}


def build_fmu(scene_path=None, out="ancf_beam.fmu", overrides=()) -> Path:
    """Build the co-simulation FMU of a scene (default: the embedded pendulum) at ``out``.

    ``overrides`` are ``"table.key=value"`` settings as for :func:`ancf_core.scene.load_scene`
    (e.g. ``"fmu.inputs=['root_torque']"``). The scene is validated first; the FMU bundles it as
    ``resources/scene.toml`` together with ``casadi_models`` and ``ancf_core`` as imported here,
    and a ``requirements.txt``.
    """
    from pythonfmu import FmuBuilder

    scene = load_scene(scene_path, overrides=overrides)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ancf_fmu_") as tmp:
        tmp = Path(tmp)
        (tmp / "scene.toml").write_text(dump_scene(scene))
        (tmp / "requirements.txt").write_text(REQUIREMENTS)
        packages = []
        for pkg in (casadi_models, ancf_core):
            src = Path(pkg.__file__).parent
            dst = tmp / src.name
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            packages.append(dst)
        built = FmuBuilder.build_FMU(SLAVE, dest=out, project_files=[tmp / "scene.toml",
                                     tmp / "requirements.txt", *packages],
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    complete_model_description(Path(built), _units(scene))
    return Path(built)


def _units(scene) -> dict[str, str]:
    from ancf_core.outputs import INPUTS, output_table
    from fmu.ancf_beam_fmu import PARAMETERS

    units = {d.name: d.unit for d in (*output_table(scene), *INPUTS)}
    units.update({key: unit for _, key, unit, _ in PARAMETERS})
    return units


def complete_model_description(fmu_path: Path, units: dict[str, str]) -> None:
    """Add UnitDefinitions, ``unit`` attributes and ModelStructure/InitialUnknowns in place."""
    with zipfile.ZipFile(fmu_path) as z:
        files = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(files["modelDescription.xml"])
    variables = root.find("ModelVariables")
    used = set()
    for sv in variables:
        real = sv.find("Real")
        unit = units.get(sv.get("name"))
        if real is not None and unit and unit in BASE_UNITS:
            real.set("unit", unit)
            used.add(unit)
    defs = ET.Element("UnitDefinitions")
    for unit in sorted(used):
        ET.SubElement(ET.SubElement(defs, "Unit", name=unit), "BaseUnit", BASE_UNITS[unit])
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, defs)
    structure = root.find("ModelStructure")
    outputs = [i + 1 for i, sv in enumerate(variables) if sv.get("causality") == "output"]
    if structure.find("InitialUnknowns") is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(initial, "Unknown", index=str(index))
    ET.indent(root)
    files["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
