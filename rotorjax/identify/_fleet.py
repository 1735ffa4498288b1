"""Fleets: identify many machines of one design from their records in one call (`fleet`),
locally as vmapped batches or as Ray tasks, with drift between consecutive records.

The manifest format is `rotorjax.identify._fleet_manifest`'s, the batched fit
`_fleet_fit`'s, the drift test and the outputs `_fleet_report`'s, the Ray engine
`_fleet_ray`'s; docs/fleet.md describes them for users.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ._fit import FitOptions
from ._fleet_fit import Template, fit_records
from ._fleet_manifest import FleetError, load_manifest
from ._fleet_report import ALPHA, Fleet, machines, record_from_json, record_json

ENGINES = ("local", "ray")
#: machines per chunk (one batch, one Ray task, one chunk file)
CHUNK = 16


class _Progress:
    """One updating line on stderr: machines done, failed, per second (a terminal only)."""

    def __init__(self, total, quiet):
        self.total, self.on = total, not quiet and sys.stderr.isatty()
        self.t0, self.done, self.failed = time.perf_counter(), 0, 0

    def add(self, fits):
        by = {}
        for r in fits:
            by.setdefault(r.machine, []).append(r)
        self.done += len(by)
        self.failed += sum(any(not r.converged for r in rs) for rs in by.values())
        if self.on:
            rate = self.done / max(time.perf_counter() - self.t0, 1e-9)
            sys.stderr.write(
                f"\rfleet: {self.done}/{self.total} machines, {self.failed} failed, {rate:.2f} machines/s   "
            )
            sys.stderr.flush()

    def close(self):
        if self.on:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _chunk_files(out):
    d = Path(out) / "chunks"
    return sorted(d.glob("[0-9][0-9][0-9][0-9].json")) if d.is_dir() else []


def _resumed(out, paths) -> dict:
    """{machine: [RecordFit]} of the machines a previous run's chunks hold complete."""
    done = {}
    for f in _chunk_files(out):
        try:
            doc = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise FleetError(f"--resume: cannot read {f}: {exc.__class__.__name__}: {exc}") from None
        if doc.get("parameters") != list(paths):
            raise FleetError(f"--resume: {f} holds another study's parameters ({doc.get('parameters')!r})")
        for m in doc["machines"]:
            done[m["name"]] = [record_from_json(m["name"], r, paths) for r in m["records"]]
    return done


def write_chunk(out, number, paths, fits) -> Path:
    """Write one chunk's results (atomically: a finished chunk is never half a file)."""
    d = Path(out) / "chunks"
    d.mkdir(parents=True, exist_ok=True)
    by = {}
    for r in fits:
        by.setdefault(r.machine, []).append(r)
    doc = {
        "chunk": number,
        "parameters": list(paths),
        "machines": [{"name": n, "records": [record_json(r, paths) for r in rs]} for n, rs in by.items()],
    }
    f = d / f"{number:04d}.json"
    tmp = f.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, f)
    return f


def check_out(out, resume, force):
    """An --out folder that holds results is kept unless --resume (use them) or --force."""
    if out is None:
        if resume:
            raise FleetError("--resume: needs --out DIR (the folder of the run to resume)")
        return
    files = _chunk_files(out)
    if files and not resume:
        if not force:
            raise FleetError(f"--out: {out} holds the results of a run ({len(files)} chunks); use --resume or --force")
        for f in files:
            f.unlink()


def fleet(
    manifest: str | os.PathLike,
    *,
    study: str | os.PathLike | None = None,
    engine: str = "local",
    address: str | None = None,
    workers: int | None = None,
    chunk: int = CHUNK,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    force: bool = False,
    alpha: float = ALPHA,
    search: bool = True,
    quiet: bool = True,
    options: FitOptions | None = None,
    _hook: Callable[[int], None] | None = None,
) -> Fleet:
    """Identify every machine and record of a fleet manifest, and the drift between records.

    Locally (the default) the records of one shape (same speeds and sigmas) are fitted as one
    vmapped batch per chunk of `chunk` machines, from the full single-machine identification
    of the shape's first record, each record's unbalance solved linearly first; a record the
    batch does not fit acceptably gets the full single-machine search (`_fleet_fit`). With
    engine "ray" every chunk is a Ray task (retried when its worker dies). Drift: per machine
    and parameter, z = (x_to - x_from) / sqrt(std_from^2 + std_to^2) between consecutive
    records, significant where |z| exceeds the two-sided Bonferroni bound over the machine's
    parameters and pairs at family-wise level `alpha` (`_fleet_report`).

    Arguments:
        manifest: a TOML manifest (study template, [[machine]] name, records) or a CSV
            machine,date,file (see docs/fleet.md).
        study: the template (a CSV manifest needs it; overrides a TOML manifest's).
        engine: "local" or "ray"; address: a running Ray cluster's (None: start a local
            one with `workers` CPUs).
        workers: Ray CPUs of a local cluster (default: all).
        chunk: machines per chunk.
        out: a folder for the chunk files (`OUT/chunks/NNNN.json`, written as chunks land);
            resume: skip the machines its chunks hold; force: drop them.
        alpha: family-wise level of the drift test per machine.
        search: fit a record the batch missed by the single-machine search.
        quiet: no progress line (it is shown on a terminal only).
        options: override the study's `FitOptions`.

    Returns:
        A `Fleet` (frozen): every machine's records, drifts and the ranking.

    Raises:
        FleetError (a ValueError): a bad manifest or template, one line. Bad records do not
        raise: they fail alone, with their line as the record's reason.
    """
    t0 = time.perf_counter()
    if engine not in ENGINES:
        raise FleetError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    if not isinstance(chunk, int) or chunk < 1:
        raise FleetError(f"chunk: must be a positive integer, got {chunk!r}")
    if not 0.0 < alpha < 1.0:
        raise FleetError(f"alpha: must be in (0, 1), got {alpha!r}")
    man, data, tname, tbase = load_manifest(manifest, study=study)
    check_out(out, resume, force)
    recs = man.records
    template = None
    for rec in recs:  # the template study is loaded with the first record that reads
        try:
            template = Template(data, tname, tbase, man.base, rec)
            break
        except FleetError:
            raise
        except ValueError:
            continue
    if template is None:
        template = Template(data, tname, tbase, man.base, recs[0])  # raises the first record's line
    opts = options or template.study.options
    paths = template.paths
    done = _resumed(out, paths) if (out is not None and resume) else {}
    todo = [(n, rs) for n, rs in man.machines if n not in done]
    chunks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]
    pad = max((sum(len(rs) for _, rs in ch) for ch in chunks), default=1)  # one batch shape per run
    # new chunks after the highest number there (a resumed run never overwrites a kept chunk)
    first = max((int(f.stem) + 1 for f in _chunk_files(out)), default=0) if out is not None else 0
    progress = _Progress(len(man.machines), quiet)
    progress.add([r for rs in done.values() for r in rs])
    results = dict(done)
    t_fit = time.perf_counter()
    try:
        if engine == "local":
            for k, ch in enumerate(chunks):
                if _hook is not None:
                    _hook(k)
                fits = fit_records(template, [r for _, rs in ch for r in rs], opts, search=search, pad_to=pad)
                if out is not None:
                    write_chunk(out, first + k, paths, fits)
                for f in fits:
                    results.setdefault(f.machine, []).append(f)
                progress.add(fits)
        else:
            from ._fleet_ray import run_chunks

            for fits in run_chunks(
                man, template, chunks, opts, address=address, workers=workers, search=search, hook=_hook, pad_to=pad
            ):
                if out is not None:
                    write_chunk(out, first + fits[0], paths, fits[1])
                for f in fits[1]:
                    results.setdefault(f.machine, []).append(f)
                progress.add(fits[1])
    finally:
        progress.close()
    fitted_s = time.perf_counter() - t_fit
    ordered = [(n, sorted(results[n], key=lambda r: r.index)) for n, _ in man.machines]
    return Fleet(
        paths=paths,
        machines=machines(ordered, paths, alpha),
        alpha=alpha,
        engine=engine,
        wall_s=time.perf_counter() - t0,
        fitted_s=fitted_s,
        resumed=len(done),
    )


__all__ = ["CHUNK", "ENGINES", "FleetError", "fleet", "write_chunk"]
