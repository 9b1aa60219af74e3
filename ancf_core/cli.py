"""The ``ancf`` command line: run a scene, summarise its model.

A command that ends short says why in one line on stderr, never a traceback: status 2 for bad
input (scene, options, ``--out``), 1 for a failed run, a missing extra or an unexpected error,
128 + the signal for SIGINT, SIGHUP or SIGTERM (:mod:`ancf_core.run.failures`, ``ANCF_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

EPILOG = """examples:
  ancf run                                   the embedded default scene (the paper's pendulum)
  ancf run examples/scenes/pendulum_g50.toml --out out/g50
  ancf run --set beam.elements=6 --set solver.t_end=2 --out out/six
  ancf run --sensitivity material.E --sensitivity gravity.g --out out/sens
  ancf identify --data measured.csv --fit material.E --fit material.damping --out out/fit
  ancf info examples/scenes/pendulum_cable.toml
  ancf fmu build examples/scenes/pendulum_6el.toml --out pendulum.fmu
  ancf cache --clear                         remove the compiled model libraries
"""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ancf`` console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from ancf_core.scene import SceneError

    # the package's notices (a first compile, a fallback to interpreted code) on stderr, for
    # this call only: a handler left behind would write to a stale stream at the next call
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("ancf: %(message)s"))
    root = logging.getLogger("ancf_core")
    root.addHandler(handler)
    level = root.level
    root.setLevel(logging.INFO)
    from ancf_core.run import failures
    from ancf_core.run.outfolder import OutputError

    try:
        return args.func(args)
    except SceneError as err:
        print(f"ancf: invalid scene:\n{err}", file=sys.stderr)
        return 2
    except (OutputError, failures.MissingExtra) as err:
        print(f"ancf: {err}", file=sys.stderr)
        return 2 if isinstance(err, OutputError) else 1
    except KeyboardInterrupt as err:
        print("ancf: interrupted before the run returned (run.json says what was written)",
              file=sys.stderr)
        return failures.exit_status(failures.signal_of(err))
    except Exception as err:  # the last resort: one line, the traceback only when asked
        return failures.last_resort(" ".join(filter(None, (args.command, getattr(
            args, "fmu_command", None)))), err)
    finally:
        root.removeHandler(handler)
        root.setLevel(level)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ancf", description="Planar ANCF beam dynamics (Omar & Shabana 2001) on SUNDIALS IDA.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="simulate a scene and write results, scene, run info, plots")
    _scene_args(run)
    run.add_argument("--out", default="results", help="output folder (default: results)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--sensitivity", action="append", default=[], metavar="KEY",
                     help="add the columns d_<output>__d_KEY to results.csv: exact sensitivities "
                          "(IDAS forward sensitivities) to a runtime parameter, e.g. material.E, "
                          "gravity.g, material.damping, loads[0].value[1] (repeatable)")
    run.add_argument("--check", action="store_true",
                     help="run again at tolerances 100 times tighter and report the difference "
                          "of the node positions (an estimate of the error) and how long the "
                          "trajectory stays within 1 mm of it, in run.json")
    run.set_defaults(func=_run)
    info = sub.add_parser("info", help="print the model summary of a scene")
    _scene_args(info)
    info.add_argument("--outputs", action="store_true",
                      help="print the scene's output table (name, unit, description) as Markdown "
                           "instead, without building the model")
    info.set_defaults(func=_info)
    static = sub.add_parser("static", help="static equilibrium by Newton with load stepping; "
                                           "writes static.csv (one row per load step)")
    _scene_args(static)
    static.add_argument("--steps", type=int, default=None, metavar="N",
                        help="N equal load increments (default: adaptive)")
    static.add_argument("--out", default="results", help="output folder (default: results)")
    static.set_defaults(func=_static)
    fmu = sub.add_parser("fmu", help="FMI 2.0 co-simulation FMU of a scene")
    fmu_sub = fmu.add_subparsers(dest="fmu_command", required=True)
    build = fmu_sub.add_parser("build", help="build the FMU (scene and project code bundled)")
    _scene_args(build)
    build.add_argument("--out", default="ancf_beam.fmu", help="FMU file to write")
    build.add_argument("--standalone", action="store_true", help="a C binary that needs no "
                       "Python at the importer (needsExecutionTool false; docs/fmu.md)")
    build.set_defaults(func=_fmu_build)
    sweep = sub.add_parser("sweep", help="run a scene at many parameter values on "
                                         "dask.distributed; writes sweep.csv and points/<id>/")
    _scene_args(sweep)
    sweep.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="values of a scene key (repeatable; the points are their cross "
                            "product), or KEY=LO:HI[:log] with --samples")
    sweep.add_argument("--zip", action="store_true", help="zip the --vary lists instead")
    sweep.add_argument("--samples", type=int, default=None, metavar="N",
                       help="N random points from the --vary ranges")
    sweep.add_argument("--seed", type=int, default=0, help="seed of --samples (default 0)")
    sweep.add_argument("--workers", type=int, default=2, help="local worker processes")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="an existing Dask scheduler (tcp://host:port) instead of local workers")
    sweep.add_argument("--out", default="sweep", help="output folder (default: sweep)")
    sweep.set_defaults(func=_sweep)
    ident = sub.add_parser("identify", help="fit runtime parameters (material.E, "
                           "material.damping, ...) to measured outputs by least squares on exact "
                           "sensitivities; writes identification.json and fitted.csv")
    _scene_args(ident)
    ident.add_argument("--data", required=True, metavar="CSV",
                       help="measured outputs: a header 'time,<output>,...' (output names of "
                            "the scene, SI units), one row per time; '#' lines are comments")
    ident.add_argument("--fit", action="append", default=[], required=True, metavar="KEY",
                       help="a runtime parameter to fit, e.g. material.E (repeatable); it starts "
                            "from the scene's value (--set KEY=VALUE for another start)")
    ident.add_argument("--sigma", action="append", default=[], metavar="COLUMN=VALUE",
                       help="scale of a column's residual (its units, default 1), to weigh "
                            "columns of different units or noise")
    ident.add_argument("--confidence", type=float, default=0.95,
                       help="level of the confidence intervals (default 0.95)")
    ident.add_argument("--max-runs", type=int, default=50, help="model runs allowed (default 50)")
    ident.add_argument("--out", default="identification", help="output folder")
    ident.set_defaults(func=_identify)
    cache = sub.add_parser("cache", help="the compiled model libraries: folder, count, size")
    cache.add_argument("--clear", action="store_true", help="remove them all")
    cache.set_defaults(func=_cache)
    return parser


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default=None,
                   help="scene TOML file (default: embedded pendulum)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a dotted scene key, e.g. beam.elements=6 (repeatable)")


def load(args):
    """The validated scene named by the command line's scene path and --set overrides (errors
    name the file, as :func:`ancf_core.scene.load_scene` does)."""
    from ancf_core.scene import load_scene

    return load_scene(args.scene, overrides=args.overrides)


def _run(args) -> int:
    from ancf_core.run.failures import StopSignals, recorded
    from ancf_core.run.outfolder import prepare
    from ancf_core.run.simulation import check_memory

    scene = load(args)
    if args.sensitivity and not _keys_ok(scene, args.sensitivity, "--sensitivity"):
        return 2
    check_memory(scene)
    out = prepare(args.out, [args.scene] if args.scene else [])
    with recorded(out), StopSignals() as signals:  # from here on, run.json tells every end
        status, results, model = _run_in(args, scene, out, signals)
    s = results.stats
    code = "compiled" if s.get("compiled") else "interpreted"
    if s.get("compile_wall_time", 0) > 0.5:
        code += f", {s['compile_wall_time']:.1f} s to compile it first"
    print(f"t = {results['time'][-1]:g} s, {s.get('nsteps', 0)} steps, "
          f"CPU {s.get('cpu_time', 0):.2f} s ({s.get('form')}, {code}); "
          f"tip at ({results['tip_x'][-1]:.6f}, {results['tip_y'][-1]:.6f}) m")
    if "sensitivities" in s:
        keys = s["sensitivities"]["keys"]
        print(f"sensitivities to {', '.join(keys)}: CPU {s['sensitivities']['cpu_time']:.2f} s, "
              f"{len(keys) * (len(model.output_names) - 1)} columns d_<output>__d_<key>")
    print(f"wrote {out}/results.csv, scene.toml, run.json" + ("" if args.no_plots else ", plots"))
    return status


def _run_in(args, scene, out, signals):
    """``ancf run`` into the prepared folder ``out``: (exit status, results, model)."""
    from dataclasses import replace

    from ancf_core.engine.integrate import INTERRUPTED, IntegrationError
    from ancf_core.model.build import build_model
    from ancf_core.run.results import ResultsStream
    from ancf_core.run.simulation import simulate
    from ancf_core.run.summary import model_summary
    from ancf_core.studies.sensitivities import simulate_with_sensitivities

    model = build_model(scene)
    print(model_summary(model))
    status = 0
    with ResultsStream(out, model, scene.solver.compiled) as stream:
        run = dict(model=model, on_output=stream, stop=signals.stop)
        try:
            results = (simulate_with_sensitivities(scene, args.sensitivity, **run)
                       if args.sensitivity else simulate(scene, **run))
        except IntegrationError as err:
            print(f"ancf: {err}", file=sys.stderr)
            results, status = err.results, 1
            if err.reason == INTERRUPTED:  # run.json names the signal (SIGHUP, SIGTERM, ...)
                results, status = replace(results, failure=signals.reason), signals.status
    if args.check and status == 0:
        _check(scene, results, model)
    plots = [] if args.no_plots else ["tip_position.png", "energy.png", "configurations.png"]
    if plots and any(n.startswith("ry_norm_") for n in results.names):
        plots.append("ry_norm.png")
    results.write(out, also=plots)
    if plots:
        from ancf_core.run.plots import plot_all  # matplotlib: 0.6 s to import, after the run

        plot_all(results, model.beam, out)
    return status, results, model


def _keys_ok(scene, keys, option: str) -> bool:
    """Whether ``keys`` are runtime parameters of ``scene``; else say which are not (and the
    valid ones) on stderr: told before anything is built or written."""
    from ancf_core.scene.messages import SceneError
    from ancf_core.studies.parameter_keys import check_keys

    try:
        check_keys(scene, keys, option)
    except SceneError as err:
        print(f"ancf: {option}:\n{err}", file=sys.stderr)
        return False
    return True


def _identify(args) -> int:
    from ancf_core.run.failures import recorded
    from ancf_core.studies.identify import (check_data, identify, parse_sigma, read_measurements,
                                    write_identification)
    from ancf_core.engine.integrate import IntegrationError
    from ancf_core.run.outfolder import prepare
    from ancf_core.run.results import record_end

    scene = load(args)
    if not _keys_ok(scene, args.fit, "--fit"):
        return 2
    try:
        sigma = parse_sigma(args.sigma)
        data = read_measurements(args.data)
        check_data(scene, data, f"--data {args.data}")  # columns and times, before any model
    except ValueError as err:  # a SceneError too
        print(f"ancf: {err}", file=sys.stderr)
        return 2
    out = prepare(args.out, [args.scene, args.data] if args.scene else [args.data])
    with recorded(out):
        try:
            result = identify(scene, data, args.fit, sigma=sigma, confidence=args.confidence,
                              max_runs=args.max_runs)
        except IntegrationError as err:
            print(f"ancf: {err}", file=sys.stderr)
            record_end(out, err)
            return 1
        write_identification(result, out, str(args.data))
    for k in result.keys:
        lo, hi = result.intervals[k]
        print(f"{k} = {result.estimates[k]:.6g} +- {result.standard_errors[k]:.3g} "
              f"({100 * result.confidence:g} % interval [{lo:.6g}, {hi:.6g}]; start "
              f"{result.start[k]:.6g})")
    print(f"{'converged' if result.converged else 'NOT converged'} after {result.iterations} runs "
          f"({result.message}); residual norm {result.residual_norm:.4g}")
    print(f"wrote {out}/identification.json, fitted.csv, results.csv, scene.toml, run.json")
    return 0 if result.converged else 1


def _sweep(args) -> int:
    from ancf_core.run.failures import require

    # before ancf_core.studies.sweep imports it
    require(("dask", "distributed"), "ancf sweep", "sweep")
    from ancf_core.run.outfolder import prepare_sweep
    from ancf_core.scene import load_scene
    from ancf_core.studies.sweep import point_overrides, run_sweep, split_values, sweep_points

    load(args)  # the base scene is valid: bad input is reported before any worker starts
    vary = {}
    try:
        for text in args.vary:
            key, sep, values = text.partition("=")
            if not sep or not key.strip() or not values.strip():
                raise ValueError(f"--vary {text!r}: expected KEY=V1,V2,... or KEY=LO:HI[:log]")
            vary[key.strip()] = values.strip() if args.samples else split_values(values)
        points = (sweep_points(samples=args.samples, ranges=vary, seed=args.seed)
                  if args.samples else sweep_points(vary, zipped=args.zip))
    except ValueError as err:
        print(f"ancf: {err}", file=sys.stderr)
        return 2
    # a misspelt key fails every point alike: say so now, with the scene's own message
    load_scene(args.scene, overrides=point_overrides(args.overrides, points[0]))
    out = prepare_sweep(args.out)
    rows = run_sweep(args.scene, points, out, overrides=args.overrides, workers=args.workers,
                     scheduler=args.scheduler)
    done = sum(r["status"] == "ok" for r in rows)
    print(f"{done} of {len(rows)} points ok; wrote {out}/sweep.csv and {out}/points/")
    return 0 if done == len(rows) else 1


def _check(scene, results, model) -> None:
    """``--check``: the a-posteriori estimate into run.json (``solver.check``), told on stdout."""
    from ancf_core.run.check import check_accuracy

    check = check_accuracy(scene, results, model=model)
    results.stats["check"] = check.as_dict()
    if check.advice():
        results.stats.setdefault("warnings", []).append(check.advice())
    within = ("within 1 mm over the whole run" if check.horizon is None
              else f"within 1 mm up to t = {check.horizon:.4g} s")
    verdict = ("" if check.requested is None else
               f" (solver.accuracy {check.requested:g} m: "
               f"{'met' if check.within_request else 'NOT met'})")
    print(f"check at rtol {check.reference.rtol:g}: node positions differ by at most "
          f"{check.error_max:.3g} m{verdict}, {within}")


def _static(args) -> int:
    from ancf_core.run.failures import StopSignals, recorded
    from ancf_core.run.results import write_run_info
    from ancf_core.run.statics import StaticError, solve_static

    if args.steps is not None and args.steps < 1:
        print(f"ancf: --steps {args.steps}: must be >= 1", file=sys.stderr)
        return 2
    from ancf_core.run.outfolder import prepare

    scene = load(args)
    out = prepare(args.out, [args.scene] if args.scene else [])
    status, failure = 0, None
    with recorded(out), StopSignals() as signals:
        try:
            result = solve_static(scene, steps=args.steps)
        except StaticError as err:
            print(f"ancf: {err}", file=sys.stderr)
            result, failure = err.result, (signals.reason if err.interrupted else str(err))
            status = signals.status if err.interrupted else 1
        result.write(out)
        write_run_info(out, ["static.csv", "run.json"], failure)  # a later run may replace them
    if len(result.load_factors):
        print(f"load factor {result.load_factors[-1]:g} in {len(result.load_factors)} steps "
              f"({int(result.iterations.sum())} Newton iterations, {result.cuts} cuts); "
              f"tip at ({result['tip_x'][-1]:.6f}, {result['tip_y'][-1]:.6f}) m")
    print(f"wrote {out}/static.csv")
    return status


def _fmu_build(args) -> int:
    from ancf_core.run.failures import require
    from ancf_core.run.outfolder import prepare_file

    require(("pythonfmu", "fmpy"), "ancf fmu build", "fmu")
    # fmu sits above ancf_core; the command loads it only when asked (nothing else imports it)
    from fmu.build import build_fmu
    from fmu.standalone import build_standalone_fmu

    prepare_file(args.out, ".fmu")
    builder = build_standalone_fmu if args.standalone else build_fmu
    path = builder(args.scene, args.out, overrides=args.overrides)
    print(f"wrote {path}")
    return 0


def _cache(args) -> int:
    from ancf_core.engine import codecache

    folder, libraries = codecache.cache_dir(), codecache.libraries()
    size = sum(p.stat().st_size for p in libraries) / 1e6
    if args.clear:
        for p in libraries:
            p.unlink(missing_ok=True)
            codecache.digest_path(p).unlink(missing_ok=True)
            codecache.lock_path(p).unlink(missing_ok=True)
        print(f"removed {len(libraries)} libraries ({size:.1f} MB) from {folder}")
    else:
        print(f"{folder}: {len(libraries)} compiled model libraries, {size:.1f} MB")
    return 0


def _info(args) -> int:
    from ancf_core.model.build import build_model
    from ancf_core.model.outputs import markdown_table, output_table
    from ancf_core.run.summary import model_summary

    scene = load(args)
    print(markdown_table(output_table(scene)) if args.outputs
          else model_summary(build_model(scene)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
