"""Parameter sweeps on dask.distributed: every point a plain run of the scene with some keys set.

:func:`sweep_points` makes the points (the cross product of value lists, the lists zipped, or
random samples from ranges); :func:`run_sweep` runs them on a Dask cluster (a LocalCluster of
worker processes, or an existing scheduler) and writes::

    DIR/sweep.csv                    one row per point: id, the varied values, status, summary
    DIR/points/<id>/results.csv      the point's outputs (and scene.toml, run.json)

The compiled libraries are built once, before any point runs, for every model structure the
points need (E, g, the damping's value and the loads' values are runtime parameters: a sweep
over them needs one library), and shared through the code cache. A failed point is recorded
with its reason and never stops the sweep. A rerun into the same DIR reuses a point's earlier
result only when it was ok and its whole scene (every value, the base scene's and the
``--set`` ones included, not only the varied keys) is the same: a changed base recomputes the
points, and failed or invalid points are run again. Dask is the ``sweep`` extra
(``pip install "ancf-beam[sweep]"``); nothing else imports it.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
from pathlib import Path
from typing import Any

SUMMARY = ("status", "reason", "t_reached", "tip_x", "tip_y", "max_reaction", "energy_drift",
           "cpu_time", "steps")
"""Summary columns of sweep.csv after the id and the varied keys: status ("ok", "failed",
"invalid"), the failure's reason, the time reached (s), the tip at the last output (m), the
largest reaction force component (N), max |E - E0| (J), CPU time (s) and integrator steps."""


def split_values(text: str) -> list[str]:
    """``"1e6,2e6"`` -> ``["1e6", "2e6"]``; commas inside brackets stay (``"[0, -5],[0, -9]"``)."""
    out, depth, current = [], 0, ""
    for c in text:
        depth += (c in "[{") - (c in "]}")
        if c == "," and depth == 0:
            out.append(current.strip())
            current = ""
        else:
            current += c
    out.append(current.strip())
    return [v for v in out if v]


def sweep_points(vary: dict[str, list[str]] | None = None, *, zipped: bool = False,
                 samples: int | None = None, ranges: dict[str, str] | None = None,
                 seed: int = 0) -> list[dict[str, str]]:
    """The points of a sweep as ``{key: TOML value text}``.

    ``vary``: value lists per scene key, combined as their cross product, or element by element
    when ``zipped`` (all lists of one length). ``samples`` > 0: that many points drawn uniformly
    (numpy's generator with ``seed``) from ``ranges``, ``key -> "lo:hi"`` or ``"lo:hi:log"``
    (log-uniform). Raises ValueError naming the offending key and value.
    """
    if samples:
        return _samples(ranges or {}, samples, seed)
    vary = vary or {}
    if not vary:
        raise ValueError("vary: give at least one key=v1,v2,... to sweep over")
    keys, lists = list(vary), [list(v) for v in vary.values()]
    for key, values in zip(keys, lists):
        if not values:
            raise ValueError(f"vary {key}: no values")
    if zipped:
        lengths = {key: len(v) for key, v in zip(keys, lists)}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"--zip: the lists differ in length {lengths}")
        combos = list(zip(*lists))
    else:
        combos = list(itertools.product(*lists))
    return [dict(zip(keys, combo)) for combo in combos]


def _samples(ranges: dict[str, str], n: int, seed: int) -> list[dict[str, str]]:
    import numpy as np

    if not ranges:
        raise ValueError("samples: give ranges, key=lo:hi or key=lo:hi:log")
    rng = np.random.default_rng(seed)
    columns = {}
    for key, text in ranges.items():
        parts = text.split(":")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except (IndexError, ValueError):
            raise ValueError(f"range {key}={text!r}: expected lo:hi or lo:hi:log") from None
        log = len(parts) == 3 and parts[2] == "log"
        if len(parts) > 3 or len(parts) == 3 and not log or not lo < hi or log and lo <= 0:
            raise ValueError(f"range {key}={text!r}: expected lo < hi (lo > 0 for :log)")
        u = rng.uniform(np.log(lo), np.log(hi), n) if log else rng.uniform(lo, hi, n)
        columns[key] = np.exp(u) if log else u
    return [{key: repr(float(columns[key][i])) for key in ranges} for i in range(n)]


def point_overrides(overrides, values: dict[str, str]) -> list[str]:
    """The ``--set`` settings of one point: the sweep's fixed ones, then the point's values."""
    return [*overrides, *(f"{k}={v}" for k, v in values.items())]


def point_id(index: int) -> str:
    """Folder name of the point ``index`` (0-based): ``p0000``."""
    return f"p{index:04d}"


POINT_FILES = ("summary.json", "results.csv", "scene.toml", "run.json")
"""The files :func:`run_point` writes into a point's folder; an earlier run's are removed first,
so that a point rerun on another base scene never shows the old results beside its new row."""


def scene_digest(scene) -> str:
    """SHA-256 of the scene's full TOML text (every key, :func:`ancf_core.scene.dump_scene`):
    what a stored point result is keyed on, so that a change of any value recomputes it."""
    from ancf_core.scene import dump_scene

    return hashlib.sha256(dump_scene(scene).encode()).hexdigest()


def point_digest(scene_path, overrides, values: dict[str, str]) -> str | None:
    """:func:`scene_digest` of one point's scene, None when that scene is invalid."""
    from ancf_core.scene.messages import SceneError
    from ancf_core.scene import load_scene

    try:
        return scene_digest(load_scene(scene_path, overrides=point_overrides(overrides, values)))
    except SceneError:
        return None


def run_point(scene_path: str | None, overrides: list[str], values: dict[str, str],
              folder: str) -> dict[str, Any]:
    """Run one point (on a worker): the scene with ``overrides`` and then ``values`` set; write
    its files into ``folder`` and a ``summary.json`` (with the scene's :func:`scene_digest`);
    return the summary row. Never raises for a bad point: an invalid scene or a failed
    integration is a row with its reason."""
    from ancf_core.engine.integrate import IntegrationError
    from ancf_core.scene.messages import SceneError
    from ancf_core.scene import load_scene
    from ancf_core.run.simulation import simulate

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for name in POINT_FILES:
        (out / name).unlink(missing_ok=True)
    row: dict[str, Any] = {"status": "ok", "reason": ""}
    digest = None
    try:
        scene = load_scene(scene_path, overrides=point_overrides(overrides, values))
        digest = scene_digest(scene)
        try:
            results = simulate(scene, progress=False)
        except IntegrationError as err:
            results, row = err.results, {"status": "failed", "reason": str(err)}
        results.write(out)
        row.update(_summary(results))
    except SceneError as err:
        row = {"status": "invalid", "reason": str(err).replace("\n", " ")}
    except Exception as err:  # noqa: BLE001 - one bad point must not stop a sweep
        row = {"status": "failed", "reason": f"{type(err).__name__}: {err}"}
    (out / "summary.json").write_text(json.dumps({**row, "values": values,
                                                  "scene_digest": digest}))
    return row


def _summary(results) -> dict[str, Any]:
    import numpy as np

    names = results.names
    reactions = [n for n in names if n.endswith(("_fx", "_fy"))]
    E = results["energy_total"]
    s = results.stats
    return {"t_reached": float(results["time"][-1]), "tip_x": float(results["tip_x"][-1]),
            "tip_y": float(results["tip_y"][-1]),
            "max_reaction": max((float(np.abs(results[n]).max()) for n in reactions), default=0.0),
            "energy_drift": float(np.abs(E - E[0]).max()), "cpu_time": float(s.get("cpu_time", 0)),
            "steps": int(s.get("nsteps", 0))}


def prepare_libraries(scene_path, overrides, points) -> int:
    """Compile (or find in the cache) the libraries of every model structure the points need,
    once, before the workers start; returns how many structures there are. Points whose scene
    is invalid are left to :func:`run_point` to report."""
    from ancf_core.engine import codecache
    from ancf_core.engine.compiled import outputs_request, prepare
    from ancf_core.engine.options import SolverOptions
    from ancf_core.engine.stepper import engine_key, engine_request
    from ancf_core.model.build import build_model
    from ancf_core.model.parameters import structure_key
    from ancf_core.scene import load_scene
    from ancf_core.scene.messages import SceneError

    seen = set()
    for values in points:
        try:
            scene = load_scene(scene_path, overrides=point_overrides(overrides, values))
        except SceneError:
            continue
        options = SolverOptions.of(scene)
        # the engine's own key, from the scene without a build: a model is built per library
        key = engine_key(structure_key(scene, tuple(scene.fmu.inputs)), options)
        if key in seen or not codecache.use_compiled(scene.solver.compiled):
            continue
        seen.add(key)
        model = build_model(scene)
        prepare(engine_request(model, options), outputs_request(model),
                compiled=scene.solver.compiled)
    return len(seen)


def run_sweep(scene_path, points: list[dict[str, str]], out, *, overrides=(), workers: int = 2,
              scheduler: str | None = None, progress: bool | None = None) -> list[dict[str, Any]]:
    """Run ``points`` (:func:`sweep_points`) of the scene file ``scene_path`` (None: the
    embedded pendulum) with ``overrides`` on dask.distributed: a LocalCluster of ``workers``
    processes (>= 1), or the scheduler at ``scheduler`` (``tcp://host:port``). Writes
    ``out/sweep.csv`` and ``out/points/<id>/``; a point done ok in ``out`` on the same whole
    scene is reused, every other point (a changed scene, failed, invalid) is run.
    Returns the rows of sweep.csv. Raises ValueError naming ``workers`` before anything runs."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r}: must be an integer >= 1 (local worker "
                         f"processes)")
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    out = Path(out)
    (out / "points").mkdir(parents=True, exist_ok=True)
    scene_arg = None if scene_path is None else str(Path(scene_path).resolve())
    overrides = list(overrides)
    rows = {point_id(i): _done(out / "points" / point_id(i), points[i],
                               point_digest(scene_arg, overrides, points[i]))
            for i in range(len(points))}
    todo = [i for i in range(len(points)) if rows[point_id(i)] is None]
    prepare_libraries(scene_arg, overrides, [points[i] for i in todo])
    if todo:
        cluster = None if scheduler else LocalCluster(n_workers=workers, threads_per_worker=1,
                                                      processes=True, dashboard_address=None)
        with Client(scheduler or cluster) as client:
            futures = {client.submit(run_point, scene_arg, overrides, points[i],
                                     str((out / "points" / point_id(i)).resolve()),
                                     key=f"ancf-point-{out.resolve()}-{i}", pure=False): i
                       for i in todo}
            bar = tqdm(total=len(todo), unit="point", disable=None if progress is None
                       else not progress)
            for future in as_completed(futures):
                rows[point_id(futures[future])] = future.result()
                bar.update(1)
                _write_table(out, points, rows)
            bar.close()
        if cluster is not None:
            cluster.close()
    return _write_table(out, points, rows)


def _done(folder: Path, values: dict[str, str], digest: str | None) -> dict[str, Any] | None:
    """The summary of this point from an earlier run into the folder (its summary.json) when
    that run was ok, of the same values and the same whole scene (``digest``,
    :func:`scene_digest`; None for an invalid scene, never reused), else None: run it."""
    try:
        row = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    same = digest is not None and row.get("scene_digest") == digest
    return row if same and row.get("values") == values and row.get("status") == "ok" else None


def _write_table(out: Path, points, rows) -> list[dict[str, Any]]:
    keys = list(points[0]) if points else []
    table = []
    for i, values in enumerate(points):
        row = rows.get(point_id(i)) or {"status": "pending"}
        table.append({"id": point_id(i), **values, **{c: row.get(c, "") for c in SUMMARY},
                      "folder": f"points/{point_id(i)}"})
    with open(out / "sweep.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["id", *keys, *SUMMARY, "folder"])
        writer.writeheader()
        writer.writerows(table)
    return table
