"""One provenance envelope for every result in ``benchmarks/data``, and its JSON and CSV writers.

A study takes the envelope when it starts (the load average is the one it started under) and
hands it to the writer at the end, which adds the wall time and the load at the end::

    prov = envelope(command("benchmarks.scaling", argv))
    ...
    write_json(path, {"rows": rows}, prov)       # {"provenance": {...}, "rows": [...]}
    write_csv(path, rows, prov, notes={...})     # "# key: value" lines, then the table

The envelope: ``commit`` (``git rev-parse HEAD``) and ``dirty`` (tracked files changed),
``date`` (UTC, ISO 8601, at the start), ``machine`` (platform, CPU model, core count), ``load``
(1, 5 and 15 min load averages at the start), ``versions`` (python, the installed
distributions of :data:`PACKAGES` and any ``extra`` ones from :mod:`importlib.metadata`, and
SUNDIALS as scikit-sundae reports it) and the ``command``. The writers add ``wall_s`` (the run's
wall time, s) and ``load_end``.

A ``--quick`` run writes only where its ``--json`` / ``--out`` option says (:func:`output`), so
that trying a study leaves ``benchmarks/data`` as it was.
"""

from __future__ import annotations

import csv
import datetime
import json
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data"
# distributions whose versions every envelope records when installed (scikit-sundae bundles
# SUNDIALS: its version is the SUNDIALS build's)
PACKAGES = ("ancf-beam", "numpy", "scipy", "casadi", "scikit-sundae")


def envelope(command: str, extra: tuple[str, ...] = ()) -> dict:
    """Provenance of a run that starts now: commit, date, machine, load, versions, command.

    ``command`` is the command line that reproduces the result (:func:`command` builds it);
    ``extra`` names more distributions whose versions to record (e.g. ``("exudyn",)``).
    """
    return {"commit": _git("rev-parse", "HEAD") or "unknown", "dirty": _dirty(),
            "date": _now().strftime("%Y-%m-%dT%H:%M:%SZ"),
            "machine": {"platform": platform.platform(), "cpu_model": cpu_model(),
                        "cores": os.cpu_count()},
            "load": _load(), "versions": versions(extra), "command": command}


def command(module: str, argv: list[str] | None = None) -> str:
    """``python -m <module> <args>``: the command line of a study (``argv`` default sys.argv[1:])."""
    args = sys.argv[1:] if argv is None else [str(a) for a in argv]
    return " ".join(["python", "-m", module, *args])


def output(given: str | Path | None, default: str | Path, quick: bool = False) -> Path | None:
    """Where a study writes: ``given``, else ``default`` unless ``quick`` (then nowhere)."""
    if given:
        return Path(given)
    return None if quick else Path(default)


def finish(prov: dict) -> dict:
    """The envelope with ``wall_s`` (s since its ``date``) and ``load_end`` added."""
    start = datetime.datetime.strptime(prov["date"], "%Y-%m-%dT%H:%M:%SZ").replace(
        tzinfo=datetime.timezone.utc)
    return {**prov, "wall_s": round((_now() - start).total_seconds()), "load_end": _load()}


def stamped(result: dict, prov: dict) -> dict:
    """``result`` with the finished envelope first, under ``"provenance"``."""
    return {"provenance": finish(prov), **{k: v for k, v in result.items() if k != "provenance"}}


def write_json(path: str | Path, result: dict, prov: dict, indent: int = 1) -> Path:
    """Write ``result`` with the envelope under ``"provenance"`` (floats of numpy as float)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(stamped(result, prov), indent=indent, default=_plain) + "\n")
    return path


def write_csv(path: str | Path, rows: list[dict], prov: dict, notes: dict | None = None,
              float_format: str | None = ".6g") -> Path:
    """Write ``rows`` as CSV under leading ``# key: value`` lines: the envelope (nested keys
    dotted, e.g. ``machine.cores``), then the study's ``notes``. Floats are written with
    ``float_format`` (None: Python's shortest repr); the columns are the rows' keys in order of first appearance."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = list(dict.fromkeys(k for row in rows for k in row))
    with path.open("w", newline="", encoding="utf-8") as f:
        f.writelines(f"# {k}: {v}\n" for k, v in header_lines(finish(prov)))
        f.writelines(f"# {k}: {v}\n" for k, v in (notes or {}).items())
        w = csv.DictWriter(f, fieldnames=fields, restval="")
        w.writeheader()
        for row in rows:
            w.writerow({k: format(float(v), float_format) if float_format and _is_float(v) else v
                        for k, v in row.items()})
    return path


def read_csv_header(path: str | Path) -> dict[str, str]:
    """The ``# key: value`` lines at the top of a CSV written by :func:`write_csv`."""
    out = {}
    with Path(path).open(encoding="utf-8") as f:
        for line in f:
            if not line.startswith("#"):
                break
            key, _, value = line[1:].strip().partition(": ")
            out[key] = value
    return out


def header_lines(prov: dict, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted key, value) pairs of a (nested) envelope; lists space-separated."""
    out = []
    for k, v in prov.items():
        if isinstance(v, dict):
            out += header_lines(v, f"{prefix}{k}.")
        else:
            if isinstance(v, (list, tuple)):
                v = " ".join(map(str, v))
            out.append((prefix + k, str(v).lower() if isinstance(v, bool) else v))
    return out


def versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """python and every installed distribution of :data:`PACKAGES` and ``extra``."""
    out = {"python": platform.python_version()}
    for name in (*PACKAGES, *extra):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    try:  # the SUNDIALS that scikit-sundae was built with
        import sksundae

        out["sundials"] = sksundae.SUNDIALS_VERSION
    except (ImportError, AttributeError):
        pass
    return out


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), else platform's processor or machine."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _now() -> datetime.datetime:
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)


def _load() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def _dirty() -> bool | None:
    """Whether tracked files differ from the commit (None outside a git checkout)."""
    status = _git("status", "--porcelain", "--untracked-files=no")
    return None if status is None else bool(status)


def _is_float(v) -> bool:
    return isinstance(v, float) or type(v).__name__ in ("float64", "float32")


def _plain(v):
    """JSON for numpy scalars and arrays (and anything else as its string)."""
    if hasattr(v, "tolist"):
        return v.tolist()
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)
