"""What the standalone FMU (``ancf fmu build --standalone``) costs against the direct run and
the Python FMU, and how long an instance takes to be ready: 1 s of the default pendulum (and its
6- and 24-element meshes) at 1 ms and 10 ms communication steps.

::

    pin  o===========================================o  tip     the embedded default scene:
       root (0, 0)   12 shear elements, L = 1.2 m                 E = 0.7 MPa, released from rest

Modes, each timed in process CPU around the time stepping only, the least of ``--repeats``:

1. ``direct``: :func:`ancf_core.run.simulation.simulate` (outputs every dt_out = 0.01 s);
2. ``standalone (fmpy)``: the standalone FMU driven by :mod:`fmu.master` (doStep and a getReal
   of every output per step) in this process, interleaved with (1): side by side;
3. ``standalone (C host)``: the same FMU driven by a C program (compiled here, below), the same
   calls without Python: what the FMU itself costs;
4. ``python FMU``: the Python FMU of the same scene in a fresh importer process
   (:func:`benchmarks.fmu_overhead.run_fmu`).

Instantiation: wall time of fmi2Instantiate, fmi2SetupExperiment and initialisation (where the
model and the integrator are made), the first in a process with the library's loading
(``first``), later ones without (the median; fmpy in this process and the C host, whose runs
are interleaved with (1) and (2), one process each). The tip's
largest distance between the standalone and the Python FMU at the communication points is
printed too.

A second table: issue 31's control loop (:mod:`benchmarks.fmu_loop`: a PD law recomputing the
root torque at every 1 ms step through fmpy in a fresh process, ``loop``; the torque held,
``held``; ``simulate()``, ``direct``) on standalone FMUs of
``examples/scenes/pendulum_root_torque.toml`` with the accuracy's integrator, IDA and Bathe at a
fixed step, the loop's tip at 1 s against the same loop on a standalone FMU at rtol 1e-10.

Prints Markdown tables and writes ``benchmarks/data/fmu_standalone.json``; the tables are in
``docs/fmu.md``, "Standalone FMU"::

    python -m benchmarks.fmu_standalone [--elements 6 12 24] [--steps 1e-3 1e-2] [--repeats 5]
    python -m benchmarks.fmu_standalone --quick      # 6 elements, h = 1e-3 s, 2 runs each
    python -m benchmarks.fmu_standalone --markdown   # the table of the stored data, no runs
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ancf_core.engine import codecache
from ancf_core.model.build import build_model
from ancf_core.run.simulation import simulate
from ancf_core.scene import load_scene
from fmu.build import build_fmu
from fmu.master import Unpacked
from fmu.standalone import build_standalone_fmu

from benchmarks import fmu_loop, provenance
from benchmarks.fmu_overhead import run_fmu

DATA = provenance.DATA / "fmu_standalone.json"
OVERRIDES = ("outputs.ry_norm_at=[]",)  # fmu_overhead's scene, at the default solver.accuracy
TIMING_HOST = r"""
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
typedef void *C;
typedef struct { void (*logger)(void *, const char *, int, const char *, const char *, ...);
                 void *(*alloc)(size_t, size_t); void (*free)(void *); void *step; void *env; } CB;
static void logger(void *e, const char *n, int s, const char *c, const char *m, ...) {
  (void)e, (void)c; fprintf(stderr, "[%s %d] %s\n", n, s, m); }
static double now(clockid_t id) { struct timespec t; clock_gettime(id, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(int argc, char **argv) {
  void *lib; C (*inst)(const char *, int, const char *, const char *, const CB *, int, int);
  int (*setup)(C, int, double, double, int, double), (*enter)(C), (*exit_)(C), (*term)(C);
  int (*step)(C, double, double, int), (*get)(C, const unsigned *, size_t, double *);
  void (*fr)(C); CB cb = {logger, calloc, free, NULL, NULL};
  unsigned vr[256]; double out[256]; size_t nvr = 0; char *tok;
  int steps = atoi(argv[4]), repeats = atoi(argv[6]), r, k;
  double h = atof(argv[5]), w0 = now(CLOCK_MONOTONIC);
  for (tok = strtok(argv[7], ","); tok && nvr < 256; tok = strtok(NULL, ","))
    vr[nvr++] = (unsigned)atoi(tok);
  if (!(lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL))) {
    fprintf(stderr, "%s\n", dlerror());
    return 2;
  }
  *(void **)&inst = dlsym(lib, "fmi2Instantiate");
  *(void **)&setup = dlsym(lib, "fmi2SetupExperiment");
  *(void **)&enter = dlsym(lib, "fmi2EnterInitializationMode");
  *(void **)&exit_ = dlsym(lib, "fmi2ExitInitializationMode");
  *(void **)&term = dlsym(lib, "fmi2Terminate");
  *(void **)&step = dlsym(lib, "fmi2DoStep");
  *(void **)&get = dlsym(lib, "fmi2GetReal");
  *(void **)&fr = dlsym(lib, "fmi2FreeInstance");
  printf("{\"ready\": [");
  for (r = 0; r <= repeats; ++r) {
    double w = r ? now(CLOCK_MONOTONIC) : w0, cpu;
    C c = inst("beam", 1, argv[2], argv[3], &cb, 0, 0);
    if (!c || setup(c, 0, 0, 0, 0, 0) || enter(c) || exit_(c)) return 3;
    printf("%s[%.9g, ", r ? ", " : "", now(CLOCK_MONOTONIC) - w);
    cpu = now(CLOCK_PROCESS_CPUTIME_ID);
    for (k = 0; k < steps; ++k) if (step(c, k * h, h, 1) || get(c, vr, nvr, out)) return 4;
    printf("%.9g]", now(CLOCK_PROCESS_CPUTIME_ID) - cpu);
    term(c); fr(c);
  }
  printf("]}\n");
  return 0;
}
"""


def least(run, repeats: int):
    """The least of ``repeats`` calls of ``run`` (after one that loads what it needs)."""
    run()
    return min(run() for _ in range(repeats))


def direct_cpu(scene, model) -> float:
    cpu = time.process_time()
    simulate(scene, model=model, progress=False)
    return time.process_time() - cpu


def fmpy_cpu(fmu: Unpacked, h: float) -> float:
    beam = fmu.instance("beam", logging=False)
    beam.initialize()
    cpu = time.process_time()
    beam.run(1.0, h)
    cpu = time.process_time() - cpu
    beam.free()
    return cpu


def fmpy_ready(fmu: Unpacked) -> float:
    """Wall time (s) from fmi2Instantiate to the end of initialisation in this process."""
    wall = time.perf_counter()
    beam = fmu.instance("beam", logging=False)
    beam.initialize()
    wall = time.perf_counter() - wall
    beam.free()
    return wall


def c_host(folder: Path) -> Path:
    """The timing host, compiled into ``folder``."""
    cc = codecache.compiler()
    if cc is None:
        raise SystemExit("the C host needs a C compiler")
    source, exe = folder / "timing_host.c", folder / "timing_host"
    source.write_text(TIMING_HOST)
    subprocess.run([cc, "-O1", "-o", str(exe), str(source), "-ldl"], check=True)
    return exe


def c_host_run(exe: Path, fmu: Unpacked, h: float, repeats: int) -> dict:
    """The C host in a process of its own: least stepping CPU (s) of ``repeats`` runs after a
    first one, the first instance's ready time (s, the library's loading included) and the
    median of the later ones'."""
    md = fmu.md
    library = Path(fmu.folder) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    vrs = ",".join(str(fmu.vr[n]) for n in fmu.outputs)
    done = subprocess.run([str(exe), str(library), md.guid, Path(fmu.folder, "resources").as_uri(),
                           str(int(round(1.0 / h))), repr(h), str(repeats), vrs],
                          capture_output=True, text=True, check=True, env={"PATH": "/usr/bin:/bin"})
    ready = json.loads(done.stdout)["ready"]
    return {"cpu": min(r[1] for r in ready[1:]), "first": ready[0][0],
            "later": statistics.median(r[0] for r in ready[1:])}


def tip_difference(fmu: Unpacked, python: dict, h: float) -> float:
    beam = fmu.instance("beam", logging=False)
    beam.initialize()
    ours = beam.run(1.0, h)
    beam.free()
    tip = np.column_stack([ours["tip_x"], ours["tip_y"]])
    return float(np.max(np.linalg.norm(tip - python["tip"], axis=1)))


def measure(elements: int, steps, repeats: int, tmp: Path, exe: Path) -> list[dict]:
    overrides = [f"beam.elements={elements}", *OVERRIDES]
    scene = load_scene(None, overrides=overrides)
    model = build_model(scene)
    standalone = Unpacked(build_standalone_fmu(None, tmp / f"c{elements}.fmu", overrides))
    python = build_fmu(None, tmp / f"py{elements}.fmu", overrides=overrides)
    rows = []
    try:
        wall = time.perf_counter()  # the first instance in this process loads the library
        first = standalone.instance("first", logging=False)
        first.initialize()
        first_ready = time.perf_counter() - wall
        first.free()
        later = statistics.median(fmpy_ready(standalone) for _ in range(max(repeats, 5)))
        for h in steps:
            direct, fmpy, host = [], [], []
            for _ in range(repeats + 1):  # interleaved: the machine's load hits all alike
                direct.append(direct_cpu(scene, model))
                fmpy.append(fmpy_cpu(standalone, h))
                host.append(c_host_run(exe, standalone, h, 1))
            d, f = min(direct[1:]), min(fmpy[1:])
            c = {"cpu": min(r["cpu"] for r in host[1:]),
                 "first": statistics.median(r["first"] for r in host),
                 "later": statistics.median(r["later"] for r in host)}
            p = run_fmu(python, 1.0, h, repeats)
            rows.append({"elements": elements, "h": h, "direct_cpu": d, "fmpy_cpu": f,
                         "fmpy_ratio": f / d, "c_host_cpu": c["cpu"], "c_host_ratio": c["cpu"] / d,
                         "python_fmu_cpu": p["cpu"], "python_fmu_ratio": p["cpu"] / d,
                         "ready_first_fmpy_s": first_ready, "ready_later_fmpy_s": later,
                         "ready_first_c_s": c["first"], "ready_later_c_s": c["later"],
                         "tip_vs_python_fmu_m": tip_difference(standalone, p, h)})
    finally:
        standalone.close()
    return rows


def loop_rows(bathe_step: float, repeats: int, tmp: Path) -> list[dict]:
    """Issue 31's loop on standalone FMUs (:mod:`benchmarks.fmu_loop`'s cases: the accuracy's
    choice, IDA, Bathe at ``bathe_step`` s): loop, held and direct CPU (s), their ratios, the
    loop's tip distance (m) at 1 s from the rtol 1e-10 loop."""
    scene = fmu_loop.SCENE
    span = [f"solver.t_end={fmu_loop.T_END}"]  # the FMUs' own span, which the accuracy reads
    reference = fmu_loop.run_fmu(build_standalone_fmu(scene, tmp / "loop_reference.fmu",
                                                      [*fmu_loop.REFERENCE, *span]), "loop", 1)
    cases = {"accuracy's choice (bathe, adaptive)": [], "ida": ["solver.integrator='ida'"],
             f"bathe h={bathe_step:g}": ["solver.integrator='bathe'",
                                         f"solver.step={bathe_step!r}"]}
    rows = []
    for k, (name, overrides) in enumerate(cases.items()):
        overrides = [*overrides, *span]
        path = build_standalone_fmu(scene, tmp / f"loop{k}.fmu", overrides)
        loop = fmu_loop.run_fmu(path, "loop", repeats)
        held = fmu_loop.run_fmu(path, "held", repeats)
        direct = fmu_loop.run_direct(overrides, repeats)
        rows.append({"integrator": name, "loop": loop["cpu"], "held": held["cpu"],
                     "direct": direct, "loop_per_held": loop["cpu"] / held["cpu"],
                     "held_per_direct": held["cpu"] / direct,
                     "tip_error": float(np.linalg.norm(np.subtract(loop["tip"],
                                                                   reference["tip"])))})
    return rows


def markdown(result: dict) -> str:
    lines = ["| elements | step (s) | direct CPU (s) | standalone, fmpy (x direct) | "
             "standalone, C host (x direct) | Python FMU (x direct) | ready: first / later, "
             "fmpy (ms) | ready: first / later, C (ms) | tip vs Python FMU (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(
            f"| {r['elements']} | {r['h']:g} | {r['direct_cpu']:.3f} | {r['fmpy_cpu']:.3f} "
            f"({r['fmpy_ratio']:.2f}) | {r['c_host_cpu']:.3f} ({r['c_host_ratio']:.2f}) | "
            f"{r['python_fmu_cpu']:.3f} ({r['python_fmu_ratio']:.2f}) | "
            f"{1e3 * r['ready_first_fmpy_s']:.1f} / {1e3 * r['ready_later_fmpy_s']:.1f} | "
            f"{1e3 * r['ready_first_c_s']:.1f} / {1e3 * r['ready_later_c_s']:.1f} | "
            f"{r['tip_vs_python_fmu_m']:.1e} |")
    if result.get("loop"):
        lines += ["", fmu_loop.markdown({"rows": result["loop"]})]
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[6, 12, 24])
    parser.add_argument("--steps", type=float, nargs="+", default=[1e-3, 1e-2])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--bathe-step", type=float, default=1e-3, help="s, the loop's Bathe")
    parser.add_argument("--quick", action="store_true", help="6 elements, 1 ms, 2 runs")
    parser.add_argument("--markdown", action="store_true", help="the stored data's table")
    parser.add_argument("--json", default=None,
                        help=f"default {DATA.relative_to(provenance.ROOT)}")
    args = parser.parse_args(argv)
    if args.markdown:
        result = json.loads(Path(args.json or DATA).read_text())
        print(markdown(result))
        return result
    if args.quick:
        args.elements, args.steps, args.repeats = [6], [1e-3], 2
    prov = provenance.envelope(provenance.command("benchmarks.fmu_standalone", argv))
    tmp = Path(tempfile.mkdtemp(prefix="ancf_fmu_standalone_"))
    try:
        exe = c_host(tmp)
        rows = [r for n in args.elements for r in measure(n, args.steps, args.repeats, tmp, exe)]
        loop = loop_rows(args.bathe_step, args.repeats, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {"rows": rows, "loop": loop}
    path = provenance.output(args.json, DATA, args.quick)
    if path:
        provenance.write_json(path, result, prov)
    print(markdown(result))
    return result


if __name__ == "__main__":
    main()
