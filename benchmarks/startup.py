"""Start-up of ``ancf run``: how long until the integrator steps, first and later runs.

Each run is a fresh process, ``python -m ancf_core.cli run SCENE --no-plots``, with a fresh code
cache per scene at the first run. "Start" is the wall time from spawning the process to the
integrator's first step (``started_at`` in run.json), "total" until the process exits. Runs 2
and 3 of a scene find its compiled libraries in the cache; the interpreted runs
(``ANCF_DISABLE_COMPILE=1``) compile nothing. The processes run in the repository root, so
that ``-m ancf_core.cli`` is this checkout's.

    python -m benchmarks.startup [--quick] [--json FILE]

About 30 s; writes ``benchmarks/data/startup.json``. ``--quick``: the pendulum only, one run
each way; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import provenance

ROOT = provenance.ROOT
SCENES = {"pendulum (12 shear elements)": None,
          "pendulum_cable (12 cable elements)": ROOT / "examples" / "scenes" / "pendulum_cable.toml"}
RUNS = 3


def one_run(scene: Path | None, cache: Path, out: Path, compiled: bool) -> dict:
    """Wall times (s) of one ``ancf run`` process: to the first step, in all; its CPU of IDAS."""
    env = dict(os.environ, ANCF_CACHE_DIR=str(cache), ANCF_DISABLE_COMPILE="0" if compiled else "1")
    cmd = [sys.executable, "-m", "ancf_core.cli", "run", *([str(scene)] if scene else []),
           "--no-plots", "--out", str(out)]
    t0 = time.time()
    subprocess.run(cmd, env=env, cwd=ROOT, check=True, capture_output=True, text=True)
    total = time.time() - t0
    stats = json.loads((out / "run.json").read_text())["solver"]
    return {"start_s": stats["started_at"] - t0, "total_s": total,
            "compile_wall_s": stats.get("compile_wall_time", 0.0), "compiled": stats["compiled"],
            "run_cpu_s": stats["cpu_time"]}


def main(argv=None) -> dict:
    """Run every scene RUNS times compiled (fresh cache) and interpreted; print, write JSON."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the pendulum, one run each way")
    p.add_argument("--json", default=None, help="default benchmarks/data/startup.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.startup", argv))
    scenes, runs = (dict(list(SCENES.items())[:1]), 1) if args.quick else (SCENES, RUNS)
    rows = []
    with tempfile.TemporaryDirectory(prefix="ancf_startup_") as tmp:
        for label, scene in scenes.items():
            cache = Path(tmp) / f"cache_{len(rows)}"
            for compiled in (True, False):
                for k in range(runs):
                    r = one_run(scene, cache, Path(tmp) / "out", compiled)
                    rows.append({"scene": label, "run": k + 1, **r})
                    print(f"{label:36s} {'compiled' if r['compiled'] else 'interpreted':11s} run {k + 1}: "
                          f"first step after {r['start_s']:.2f} s, exit after {r['total_s']:.2f} s "
                          f"(compiling {r['compile_wall_s']:.2f} s, run CPU {r['run_cpu_s']:.3f} s)",
                          flush=True)
    info = {"rows": rows}
    path = provenance.output(args.json, provenance.DATA / "startup.json", args.quick)
    if path:
        provenance.write_json(path, info, prov)
    return info


if __name__ == "__main__":
    main()
