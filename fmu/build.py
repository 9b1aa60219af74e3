"""Build the FMU of a scene: pythonfmu packs the slave, the project's own code and the scene;
the model description is then completed with units and initial unknowns (pythonfmu 0.7 writes
neither, and fmpy's validation requires the latter)."""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import ancf_core
import casadi_models
from ancf_core.scene import dump_scene, load_scene

log = logging.getLogger(__name__)
SLAVE = Path(__file__).with_name("ancf_beam_fmu.py")
MODEL_IDENTIFIER = "ancf_beam"  # the slave's modelName
REQUIREMENTS = ("casadi>=3.8.2\nnumpy>=1.26\nscipy>=1.11\ntqdm>=4.66\n"
                "scikit-sundae>=1.2.0,<1.3\n")
"""What the importing Python (>= 3.11) needs (pythonfmu bundles no interpreter): docs/fmu.md."""
SHIM = Path(__file__).with_name("status_shim.c")
BUNDLE = Path(__file__).with_name("ancf_beam_bundle.py")  # shipped next to the slave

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

    The FMU is built as a hidden file beside ``out`` and moved to ``out`` (:func:`os.replace`)
    only once complete: a build that fails or is interrupted leaves no file at ``out`` (an
    earlier FMU there stays as it was) and removes its partial one.
    """
    scene = load_scene(scene_path, overrides=overrides)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # beside out, so that os.replace is a rename on one file system; ".fmu": pythonfmu takes a
    # dest of that suffix as the file to write
    part = out.with_name(f".{out.stem}.{os.getpid()}.part.fmu")
    try:
        built = _build(scene, part)
        os.replace(built, out)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return out


def _build(scene, dest: Path) -> Path:
    """Build the complete FMU of ``scene`` at ``dest``; return the file written."""
    from pythonfmu import FmuBuilder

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
        lib = tmp / "lib"
        lib.mkdir()
        for path in _compiled_libraries(scene):
            from ancf_core.engine.codecache import digest_path

            shutil.copy2(path, lib / path.name)
            shutil.copy2(digest_path(path), lib / digest_path(path).name)  # checked at loading
        built = FmuBuilder.build_FMU(SLAVE, dest=dest, project_files=[tmp / "scene.toml",
                                     tmp / "requirements.txt", lib, BUNDLE, *packages],
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    complete_model_description(Path(built), _units(scene), _dependencies(scene))
    _install_status_shim(Path(built))
    return Path(built)


def _compiled_libraries(scene) -> list[Path]:
    """The engine's and the outputs' libraries of ``scene`` for this platform (compiled now if
    missing), shipped in ``resources/lib`` so that a first instantiation need not compile;
    none when the scene runs interpreted or there is no compiler."""
    from ancf_core.engine import codecache
    from ancf_core.engine.compiled import outputs_request
    from ancf_core.model.build import build_model
    from ancf_core.engine.options import SolverOptions
    from ancf_core.engine.stepper import engine_request

    if not codecache.use_compiled(scene.solver.compiled):
        return []
    model = build_model(scene)
    try:
        return codecache.ensure(engine_request(model, SolverOptions.of(scene)),
                                outputs_request(model))
    except codecache.CacheFolderError:
        raise  # the user named that folder: building on without it would hide the mistake
    except codecache.CompileError as err:
        log.warning("the FMU ships no compiled model code (it compiles on first use): %s", err)
        return []


def _install_status_shim(fmu_path: Path) -> None:
    """Put fmu/status_shim.c, compiled, in front of pythonfmu's Linux binary (renamed
    <model>_pythonfmu.so): the FMI statuses of docs/fmu.md, "Errors"."""
    import fmpy
    from ancf_core.engine import codecache

    cc = codecache.compiler()
    name = f"binaries/linux64/{MODEL_IDENTIFIER}.so"
    if cc is None:
        log.warning("no C compiler: the FMU keeps pythonfmu's statuses (errors are fmi2Fatal)")
        return
    with zipfile.ZipFile(fmu_path) as z:
        files = {n: z.read(n) for n in z.namelist()}
    with tempfile.TemporaryDirectory(prefix="ancf_shim_") as tmp:
        target = Path(tmp) / "shim.so"
        headers = Path(fmpy.__file__).parent / "c-code"
        subprocess.run([cc, "-O1", "-fPIC", "-shared", f"-I{headers}", str(SHIM), "-o",
                        str(target), "-ldl"], check=True, capture_output=True, text=True)
        files[name.replace(".so", "_pythonfmu.so")] = files[name]
        files[name] = target.read_bytes()
    _write_zip(fmu_path, files)


def _dependencies(scene) -> dict[str, list[str]]:
    """The inputs each output depends on directly (feedthrough), from the outputs' symbolic
    Jacobian: the reactions are algebraic in the loads; positions and energies are not."""
    import casadi as ca
    from ancf_core.engine.compiled import state_outputs
    from ancf_core.model.build import build_model

    model = build_model(scene)
    if not model.inputs:
        return {}
    f = state_outputs(model)
    pattern = ca.jacobian(f.call(f.mx_in())[0], f.mx_in()[3]).sparsity()
    names = model.output_names[1:]
    return {names[i]: [d.name for k, d in enumerate(model.inputs) if pattern.has_nz(i, k)]
            for i in range(len(names))}


def _units(scene) -> dict[str, str]:
    from ancf_core.model.outputs import INPUTS, output_table
    from fmu.ancf_beam_bundle import scene_parameters
    from fmu.ancf_beam_bundle import load_parameters

    units = {d.name: d.unit for d in (*output_table(scene), *INPUTS)}
    units.update({p.key: p.unit for p in scene_parameters(scene)})
    units.update({p.name: p.unit for p in load_parameters(scene)})
    return units


def complete_model_description(fmu_path: Path, units: dict[str, str],
                               dependencies: dict[str, list[str]] | None = None) -> None:
    """Add UnitDefinitions, ``unit`` attributes, ModelStructure/InitialUnknowns and the outputs'
    direct dependencies on the inputs in place."""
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
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(variables)}
    name_of = {v: k for k, v in index.items()}
    if dependencies is not None and structure.find("Outputs") is not None:
        for unknown in structure.find("Outputs"):
            on = dependencies.get(name_of[unknown.get("index")], [])
            unknown.set("dependencies", " ".join(index[n] for n in on))
    if structure.find("InitialUnknowns") is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(initial, "Unknown", index=str(index))
    ET.indent(root)
    files["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    _write_zip(fmu_path, files)


def _write_zip(fmu_path: Path, files: dict[str, bytes]) -> None:
    with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
