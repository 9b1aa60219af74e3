"""Machine instructions inside IDAS per run, by part, counted with valgrind's callgrind.

CPU seconds on a shared host vary by 1.5-2x from hour to hour; instruction counts do not (the
same binary, the same inputs: the same count to the last instruction), so they compare two
versions of the code when the timings cannot. The count covers ``IDASolve`` and all it calls
(residuals, Jacobians, linear solves, IDAS's vector work), not Python, the integrator's
construction or the outputs. Needs ``valgrind`` on PATH (not a Python dependency).

    python benchmarks/instructions.py [--rtol 1e-4] [--atol-v 1e-2] [--scene S.toml] [--out J]

Runs this file under callgrind (``--child``: one warm-up run, then ``--runs`` counted ones),
prints the instructions per run and the share of each part, and adds them, with the commit of
the checkout, to ``--out`` (default ``benchmarks/data/instructions.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

PARTS = (  # (part, pattern of the symbol or library), first match wins
    ("linear solves (CSparse LU)", r"cs_|Csparse|linsol"),
    ("model code (residual, Jacobian)", r"ancf_"),
    ("IDAS vector work", r"N_V|Vaxpy|Vscale|Vlin|sundials_common"),
    ("IDAS itself", r"IDA|idas"),
    ("CasADi's call overhead", r"casadi|libstdc|libc\.so|libm\.so"),
)


def child(args) -> None:
    """The process valgrind runs: build, warm up, then the counted runs (collection is on only
    inside IDASolve)."""
    from ancf_core.model import build_model
    from ancf_core.scene import load_scene
    from ancf_core.simulate import simulate

    scene = load_scene(args.scene)
    solver = {"rtol": args.rtol, "atol": args.rtol * 1e-2, "compiled": True}
    if args.atol_v:
        solver["atol_v"] = args.atol_v
    scene = replace(scene, solver=replace(scene.solver, **solver))
    model = build_model(scene)
    for _ in range(1 + args.runs):
        r = simulate(scene, model=model, progress=False)
    print(json.dumps({"steps": r.stats["nsteps"], "residuals": r.stats["nfevals"],
                      "jacobians": r.stats["nlinsetups"]}))


def parts(annotated: str) -> tuple[int, dict]:
    """(total, {part: instructions}) from ``callgrind_annotate`` output."""
    total, by_part = 0, defaultdict(int)
    for line in annotated.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([\s\d.]+%\)\s+(.*)", line)
        if not m:
            continue
        count, where = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in where:
            total = count
            continue
        part = next((p for p, pat in PARTS if re.search(pat, where)), "other")
        by_part[part] += count
    return total, dict(by_part)


def main(argv=None) -> dict:
    """Count, print and return {instructions_per_run, parts, steps, ...}."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=None)
    p.add_argument("--rtol", type=float, default=1e-5)
    p.add_argument("--atol-v", type=float, default=0.0, help="m/s; 0: atol")
    p.add_argument("--runs", type=int, default=2)
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "data"
                                        / "instructions.json"))
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        return child(args)
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        sys.exit("valgrind (with callgrind_annotate) is needed on PATH")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no", "--toggle-collect=IDASolve",
               f"--callgrind-out-file={out}", sys.executable, __file__, "--child",
               "--rtol", str(args.rtol), "--atol-v", str(args.atol_v), "--runs", str(args.runs)]
        if args.scene:
            cmd += ["--scene", args.scene]
        run = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ), check=True)
        stats = json.loads(run.stdout.strip().splitlines()[-1])
        annotated = subprocess.run(["callgrind_annotate", "--threshold=100", str(out)],
                                   capture_output=True, text=True, check=True).stdout
    total, by_part = parts(annotated)
    # the warm-up run is counted too: collection toggles on in every IDASolve
    per_run = total / (1 + args.runs)
    result = {"date": time.strftime("%Y-%m-%d %H:%M"), "commit": _commit(), "scene": args.scene,
              "rtol": args.rtol, "atol_v": args.atol_v,
              "instructions_per_run": per_run, "per_step": per_run / stats["steps"], **stats,
              "parts": {k: v / (1 + args.runs)
                        for k, v in sorted(by_part.items(), key=lambda kv: -kv[1])}}
    print(f"rtol {args.rtol:g}, atol_v {args.atol_v:g}: {stats['steps']} steps, "
          f"{per_run / 1e6:.1f} M instructions per run inside IDASolve "
          f"({per_run / stats['steps']:.0f} per step)")
    for part, count in result["parts"].items():
        print(f"  {part:34s} {count / 1e6:8.1f} M  {100 * count / per_run:5.1f} %")
    out = Path(args.out)
    rows = json.loads(out.read_text()) if out.exists() else []
    out.write_text(json.dumps(rows + [result], indent=1))
    return result


def _commit() -> str:
    """The checkout's commit (with "+dirty" for uncommitted changes), or "unknown"."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


if __name__ == "__main__":
    main()
