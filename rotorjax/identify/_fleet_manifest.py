"""Fleet manifests (`rotorjax fleet`): which machines, which records, which study template;
and each record's measurements, read from the template with the record's files in place.

A TOML manifest::

    study = "identify/acww1000_runup.toml"      # the template (relative to the manifest)
    [[machine]]
    name = "C-01"
    records = ["C-01/2026-03.csv", "C-01/2026-09.csv"]   # one per run, in time order

The template's measurements that read a file name the record there: ``file = "{record}"``.
A record may instead be a table of files, one per templated measurement, ``records =
[{x = "C-01/03_x.csv", y = "C-01/03_y.csv"}]`` with ``file = "{record.x}"`` and ``file =
"{record.y}"`` in the template. Record paths are relative to the manifest.

A CSV manifest has the header ``machine,date,file`` (or ``file.KEY`` columns, one per key of
a record table, instead of ``file``): one row per record; a machine's records are taken in
the order of their dates (ISO dates sort as text), and the study template is given apart.

Every problem with the manifest is one `FleetError` line; a record whose files are missing
or malformed is not: it becomes that record's failure (`RecordSpec.error`), and the rest of
the fleet is fitted.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import re
from pathlib import Path

from .._errors import RotorjaxError
from ._tables import ConfigError, Context, read_toml

#: the placeholder of a record in a template's `file` value: {record} or {record.KEY}
PLACEHOLDER = re.compile(r"^\{record(?:\.([A-Za-z_][A-Za-z0-9_-]*))?\}$")


class FleetError(RotorjaxError):
    """A fleet manifest or its template is malformed (one line naming the field and value)."""


@dataclasses.dataclass(frozen=True)
class RecordSpec:
    """One record of a machine: its index in the machine's history and its files ({key: path};
    key "" for a plain ``{record}``), relative to the manifest as written."""

    machine: str
    index: int
    files: tuple  # ((key, file as written), ...)

    @property
    def label(self) -> str:
        return "+".join(f for _, f in self.files)


@dataclasses.dataclass(frozen=True)
class Manifest:
    """A read manifest: the template file, the manifest's folder, the machines in order."""

    source: str
    study: Path
    base: Path
    machines: tuple  # ((name, (RecordSpec, ...)), ...)

    @property
    def records(self) -> list:
        return [r for _, recs in self.machines for r in recs]


def _record(value, where, keys_needed, name, index):
    if isinstance(value, str):
        if keys_needed != {None}:
            want = ", ".join(sorted(k for k in keys_needed if k))
            raise FleetError(
                f"{where}: the template names {{record.KEY}} placeholders ({want}), so each record must be a table "
                f"of files {{{want.split(', ')[0]} = ...}}, got {value!r}"
            )
        if not value:
            raise FleetError(f"{where}: expected a file name, got an empty string")
        return RecordSpec(name, index, (("", value),))
    if isinstance(value, dict):
        if None in keys_needed:
            raise FleetError(f"{where}: the template's placeholder is {{record}} (one file), got a table {value!r}")
        missing = sorted(k for k in keys_needed if k not in value)
        extra = sorted(k for k in value if k not in keys_needed)
        if missing:
            raise FleetError(
                f"{where}: no file for {{record.{missing[0]}}} (the record has {', '.join(value) or 'none'})"
            )
        if extra:
            raise FleetError(f"{where}.{extra[0]}: the template has no {{record.{extra[0]}}} placeholder")
        for k, v in value.items():
            if not isinstance(v, str) or not v:
                raise FleetError(f"{where}.{k}: expected a file name (a string), got {v!r}")
        return RecordSpec(name, index, tuple(sorted(value.items())))
    raise FleetError(f"{where}: expected a file name or a table of file names, got {value!r}")


def template_keys(data: dict, source: str) -> set:
    """The placeholder keys of a template's measurements: {None} for ``{record}``, else the
    KEYs of ``{record.KEY}``; a `FleetError` when there are none or both forms."""
    found = set()
    for i, t in enumerate(data.get("measurement") or []):
        f = t.get("file") if isinstance(t, dict) else None
        if isinstance(f, str) and "{" in f:
            m = PLACEHOLDER.match(f)
            if m is None:
                raise FleetError(
                    f"{source}.measurement[{i}].file: a placeholder is {{record}} or {{record.KEY}} alone, got {f!r}"
                )
            found.add(m.group(1))
    if not found:
        raise FleetError(
            f'{source}: no measurement reads a record: set file = "{{record}}" (or "{{record.KEY}}") in the '
            "measurements that each record replaces"
        )
    if None in found and len(found) > 1:
        raise FleetError(f"{source}: use either {{record}} or {{record.KEY}} placeholders, not both")
    return found


def _read_template(path: Path, where: str):
    if not path.is_file():
        raise FleetError(f"{where}: no such study template: {str(path)!r} (relative to the manifest)")
    try:
        data, name, base = read_toml(path, "study")
    except ConfigError as exc:
        raise FleetError(f"{where}: {exc}") from None
    return data, name, base


def _machines_toml(data, source, keys_needed) -> tuple:
    ms = data.get("machine")
    if not ms:
        raise FleetError(f"{source}.machine: missing required array of tables [[machine]] (at least one)")
    if not isinstance(ms, list):
        raise FleetError(f"{source}.machine: expected an array of tables [[machine]], got {ms!r}")
    out, seen = [], set()
    for i, t in enumerate(ms):
        w = f"{source}.machine[{i}]"
        if not isinstance(t, dict):
            raise FleetError(f"{w}: expected a table (name, records), got {t!r}")
        extra = [k for k in t if k not in ("name", "records", "note")]
        if extra:
            raise FleetError(f"{w}.{extra[0]}: unknown key (a machine has name, records, note)")
        name = t.get("name")
        if not isinstance(name, str) or not name.strip():
            raise FleetError(f"{w}.name: expected a non-empty machine name, got {name!r}")
        if name in seen:
            raise FleetError(f"{w}.name: two machines named {name!r}")
        seen.add(name)
        recs = t.get("records")
        if not isinstance(recs, list) or not recs:
            raise FleetError(
                f"{w}.records: expected a non-empty list of records (one per run, in time order), got {recs!r}"
            )
        out.append((name, tuple(_record(r, f"{w}.records[{k}]", keys_needed, name, k) for k, r in enumerate(recs))))
    return tuple(out)


def _machines_csv(path: Path, keys_needed) -> tuple:
    src = path.name
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise FleetError(f"{src}: cannot read the manifest: {exc.__class__.__name__}: {exc}") from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if not rows:
        raise FleetError(f"{src}: empty manifest (expected the header machine,date,file)")
    header = [c.strip() for c in rows[0]]
    file_cols = {c: (None if c == "file" else c[5:]) for c in header if c == "file" or c.startswith("file.")}
    for need in ("machine", "date"):
        if need not in header:
            raise FleetError(f"{src}: no column {need!r} (header: {','.join(header)!r}; expected machine,date,file)")
    if not file_cols:
        raise FleetError(f"{src}: no column 'file' (or file.KEY) (header: {','.join(header)!r})")
    if set(file_cols.values()) != set(keys_needed):
        want = "file" if keys_needed == {None} else ",".join(f"file.{k}" for k in sorted(keys_needed))
        raise FleetError(
            f"{src}: the template's placeholders need the columns {want}; the header is {','.join(header)!r}"
        )
    by = {}
    for line, r in enumerate(rows[1:], start=2):
        cell = {c: (r[j].strip() if j < len(r) else "") for j, c in enumerate(header)}
        if not cell["machine"]:
            raise FleetError(f"{src} line {line}: empty machine name")
        for c in file_cols:
            if not cell[c]:
                raise FleetError(f"{src} line {line}, column {c!r}: empty file name")
        files = tuple(sorted(("" if k is None else k, cell[c]) for c, k in file_cols.items()))
        by.setdefault(cell["machine"], []).append((cell["date"], line, files))
    out = []
    for name, recs in by.items():
        recs.sort(key=lambda t: (t[0], t[1]))
        out.append((name, tuple(RecordSpec(name, k, files) for k, (_, _, files) in enumerate(recs))))
    return tuple(out)


def load_manifest(path, *, study=None) -> tuple:
    """(Manifest, template table, template name, template folder) of a TOML or CSV manifest;
    `study`: the template for a CSV manifest (or to override the TOML's ``study``)."""
    p = Path(path)
    if not p.is_file():
        raise FleetError(f"manifest: no such file: {str(path)!r}")
    base = p.resolve().parent
    if p.suffix.lower() == ".csv":
        if study is None:
            raise FleetError(f"{p.name}: a CSV manifest names no study template: give it (--study FILE)")
        tpath = Path(study)
        data, tname, tbase = _read_template(tpath, "--study")
        return Manifest(p.name, tpath.resolve(), base, _machines_csv(p, template_keys(data, tname))), data, tname, tbase
    try:
        mdata, _, _ = read_toml(p, "manifest")
    except ConfigError as exc:
        raise FleetError(str(exc)) from None
    extra = [k for k in mdata if k not in ("study", "machine", "title", "note")]
    if extra:
        raise FleetError(f"{p.name}.{extra[0]}: unknown key (a manifest has study, [[machine]], title, note)")
    if study is None:
        s = mdata.get("study")
        if not isinstance(s, str) or not s:
            raise FleetError(f"{p.name}.study: expected the study template's file (a string), got {s!r}")
        tpath = base / s
    else:
        tpath = Path(study)
    data, tname, tbase = _read_template(tpath, f"{p.name}.study")
    keys_needed = template_keys(data, tname)
    return Manifest(p.name, tpath.resolve(), base, _machines_toml(mdata, p.name, keys_needed)), data, tname, tbase


def record_tables(data: dict, rec: RecordSpec, base: Path) -> dict:
    """The template table with the record's files (absolute paths) in its placeholders."""
    out = copy.deepcopy(data)
    files = dict(rec.files)
    for t in out.get("measurement") or []:
        f = t.get("file") if isinstance(t, dict) else None
        m = PLACEHOLDER.match(f) if isinstance(f, str) else None
        if m is not None:
            t["file"] = str(base / files["" if m.group(1) is None else m.group(1)])
    return out


def record_measurements(study, data: dict, rec: RecordSpec, base: Path, source: str) -> tuple:
    """The measurements of one record (the template's, with the record's files read), on the
    template study's model; a ConfigError (one line) for missing or malformed files."""
    from ._config import _measurement

    filled = record_tables(data, rec, base)
    ctx = Context(rotor=study.rotor, base=None, unbalances=study.unbalances)
    w = f"{source}"
    ms = []
    for i, t in enumerate(filled["measurement"]):
        ms.extend(_measurement(t, f"{w}.measurement[{i}]", i, ctx))
    return tuple(ms)


__all__ = ["FleetError", "Manifest", "RecordSpec", "load_manifest", "record_measurements", "template_keys"]
