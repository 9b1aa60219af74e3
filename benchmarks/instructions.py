"""Machine instructions inside IDAS per run, by part, counted with valgrind's callgrind.

CPU seconds on a shared host vary by 1.5-2x from hour to hour; instruction counts do not (the
same binary, the same inputs: the same count to the last instruction), so they compare two
versions of the code when the timings cannot. The count covers ``IDASolve`` and all it calls
(residuals, Jacobians, linear solves, IDAS's vector work), not Python, the integrator's
construction or the outputs. Needs ``valgrind`` on PATH (not a Python dependency).

    python -m benchmarks.instructions [--rtol 1e-4] [--atol-v 1e-2] [--scene S.toml] [--out J]
    python -m benchmarks.instructions --quick    # one counted run; writes only with --out

Runs this module under callgrind (``--child``: one warm-up run, then ``--runs`` counted ones),
prints the instructions per run and the share of each part, and appends them, with the
commit of the checkout and the provenance envelope, to ``--out`` (default
``benchmarks/data/instructions.json``, a list of such records).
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
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from benchmarks import provenance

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
    from ancf_core.model.build import build_model
    from ancf_core.scene import load_scene
    from ancf_core.run.simulation import simulate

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
    p.add_argument("--out", default=None, help="default benchmarks/data/instructions.json")
    p.add_argument("--quick", action="store_true", help="one counted run; writes only with --out")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        return child(args)
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        sys.exit("valgrind (with callgrind_annotate) is needed on PATH")
    prov = provenance.envelope(provenance.command("benchmarks.instructions", argv))
    runs = 1 if args.quick else args.runs
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no", "--toggle-collect=IDASolve",
               f"--callgrind-out-file={out}", sys.executable, "-m", "benchmarks.instructions",
               "--child", "--rtol", str(args.rtol), "--atol-v", str(args.atol_v), "--runs", str(runs)]
        if args.scene:
            cmd += ["--scene", str(Path(args.scene).resolve())]
        run = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ),
                             cwd=provenance.ROOT, check=True)
        stats = json.loads(run.stdout.strip().splitlines()[-1])
        annotated = subprocess.run(["callgrind_annotate", "--threshold=100", str(out)],
                                   capture_output=True, text=True, check=True).stdout
    total, by_part = parts(annotated)
    # the warm-up run is counted too: collection toggles on in every IDASolve
    per_run = total / (1 + runs)
    # "date" and "commit" (short, "+dirty" for uncommitted changes) name the record in the list
    result = {"date": prov["date"], "commit": prov["commit"][:7] + ("+dirty" if prov["dirty"] else ""),
              "scene": args.scene, "rtol": args.rtol, "atol_v": args.atol_v,
              "instructions_per_run": per_run, "per_step": per_run / stats["steps"], **stats,
              "parts": {k: v / (1 + runs)
                        for k, v in sorted(by_part.items(), key=lambda kv: -kv[1])}}
    print(f"rtol {args.rtol:g}, atol_v {args.atol_v:g}: {stats['steps']} steps, "
          f"{per_run / 1e6:.1f} M instructions per run inside IDASolve "
          f"({per_run / stats['steps']:.0f} per step)")
    for part, count in result["parts"].items():
        print(f"  {part:34s} {count / 1e6:8.1f} M  {100 * count / per_run:5.1f} %")
    out = provenance.output(args.out, provenance.DATA / "instructions.json", args.quick)
    if out:
        rows = json.loads(out.read_text()) if out.exists() else []
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows + [provenance.stamped(result, prov)], indent=1))
    return result


if __name__ == "__main__":
    main()
