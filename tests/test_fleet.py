"""Fleets (`rotorjax fleet`, `rotorjax.identify.fleet`): a seeded synthetic fleet of 20
machines x 2 records of a small run-up template (tests/data/fleet/runup_small.toml, 49
speeds): every drifting machine flagged, at most one of the others; the batched fit's values
those of the single-machine fit on the same record; the CLI's outputs; one-line errors for bad
manifests and records (a bad machine fails alone); --resume; Ray against local (skipped where
Ray is not installed: it is an optional extra)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import rotorjax.identify as rid
from rotorjax.cli import main
from rotorjax.identify._fleet import fleet
from rotorjax.identify._fleet_manifest import FleetError
from rotorjax.identify._fleet_report import drift, z_critical
from rotorjax.identify._fleet_synthetic import synthetic_fleet

TEMPLATE = Path(__file__).parent / "data" / "fleet" / "runup_small.toml"
NOMINAL = {
    "bearing.upper.kxx": 3e7,
    "bearing.upper.kyy": 1e8,
    "unbalance.separator.kg_m": 0.01,
}
RPM = np.linspace(200.0, 2600.0, 49)


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    return synthetic_fleet(
        TEMPLATE, tmp_path_factory.mktemp("fleet"), machines=20, records=2, seed=1, rpm=RPM, nominal=NOMINAL
    )


@pytest.fixture(scope="module")
def fitted(synth):
    out = synth.manifest.parent / "out"
    return fleet(synth.manifest, out=out, chunk=8), out


def test_every_drifter_flagged_and_at_most_one_other(synth, fitted):
    fl, _ = fitted
    flagged = set(fl.flagged)
    drifters = set(synth.drifting)
    print(f"flagged {sorted(flagged)}, drifting {sorted(drifters)}, searched {fl.summary['searched']}")
    assert len(drifters) == 4
    assert drifters <= flagged, f"missed {drifters - flagged}"
    assert len(flagged - drifters) <= 1, f"false flags {flagged - drifters}"
    # the flagged parameter of a drifter is the one that drifted, and it ranks first there
    by = {m.name: m for m in fl.machines}
    for name, (path, _at, factor) in synth.drifting.items():
        top = max(by[name].drift, key=lambda d: abs(d.z))
        assert top.path == path and top.significant and (top.change > 0) == (factor > 1)
    assert [n for n, _, _ in fl.ranking][: len(drifters)] == sorted(
        drifters, key=lambda n: -max(abs(d.z) for d in by[n].drift)
    )
    assert all(r.converged for r in fl.records)


def test_values_within_their_intervals_of_the_truth(synth, fitted):
    fl, _ = fitted
    z = []
    for m in fl.machines:
        for r in m.records:
            t = np.asarray(synth.truth[m.name][r.index])
            z.append((np.asarray(r.values) - t) / np.asarray(r.std))
    z = np.asarray(z)
    # calibrated Laplace intervals: |z| rms near 1 over 40 records x 4 values, none beyond 4.5
    assert 0.7 < np.sqrt(np.mean(z**2)) < 1.4
    assert np.max(np.abs(z)) < 4.5


def test_batched_fit_is_the_single_machine_fit(synth, fitted):
    fl, _ = fitted
    by = {m.name: m for m in fl.machines}
    tables = __import__("tomllib").loads(synth.manifest.read_text())
    for name, k in (("M-010", 1),):  # a drifter after its drift (one record: each search costs a minute)
        rec = next(m for m in tables["machine"] if m["name"] == name)["records"][k]
        text = TEMPLATE.read_text().replace("{record.x}", str(synth.manifest.parent / rec["x"]))
        text = text.replace("{record.y}", str(synth.manifest.parent / rec["y"]))
        single = rid.identify(
            rid.study_from_dict(__import__("tomllib").loads(text), source="single.toml", base=TEMPLATE.parent),
            quiet=True,
        )
        got = by[name].records[k]
        assert single.converged and got.converged
        dz = (np.asarray(got.values) - single.values) / single.std_values
        assert np.max(np.abs(dz)) < 1e-3, dz  # the same optimum, to a thousandth of a std
        assert got.loss == pytest.approx(single.loss, rel=1e-6)
        assert np.asarray(got.std) == pytest.approx(single.std_values, rel=1e-3)


def test_drift_test_numbers():
    # Bonferroni over 4 parameters x 1 pair at 1 %: Phi^-1(1 - 0.01 / 8) = 3.0233
    assert z_critical(0.01, 4) == pytest.approx(3.023341, abs=1e-6)
    from rotorjax.identify._fleet_fit import RecordFit

    a = RecordFit("m", 0, ("a",), True, "ok", 1.0, 10, (100.0, 170.0), (3.0, 2.0), (), ())
    b = RecordFit("m", 1, ("b",), True, "ok", 1.0, 10, (112.0, -170.0), (4.0, 2.0), (), ())
    d = drift([a, b], ("k", "u.phase_deg"), 0.01)
    assert d[0].change == 12.0 and d[0].std == 5.0 and d[0].z == pytest.approx(2.4)
    assert not d[0].significant  # 2.4 < z_crit(0.01, 2) = 2.807
    assert d[1].change == pytest.approx(20.0)  # -170 - 170 wrapped: +20 degrees
    assert d[1].z == pytest.approx(20.0 / math.hypot(2.0, 2.0)) and d[1].significant
    # a record at its optimum that missed its acceptance test by a little noise: tested, its
    # std widened by its Birge ratio sqrt(chi2 / dof) = sqrt(12 / 8); a false minimum (chi2 /
    # dof 10) and a record not at an optimum are not tested
    edge = dataclasses.replace(b, converged=False, at_optimum=True, loss=12.0)
    d = drift([a, edge], ("k", "u.phase_deg"), 0.01)
    assert d[1].std == pytest.approx(math.hypot(2.0, 2.0 * math.sqrt(1.5))) and d[1].significant
    for bad in (dataclasses.replace(edge, loss=80.0), dataclasses.replace(edge, at_optimum=False)):
        assert not any(x.significant for x in drift([a, bad], ("k", "u.phase_deg"), 0.01))


def test_cli_outputs_and_refusals(synth, fitted, tmp_path, capsys):
    fl, _ = fitted
    out, js, png = tmp_path / "o", tmp_path / "f.json", tmp_path / "f.png"
    argv = ["--out", str(out), "--json", str(js), "--plot", str(png), "--chunk", "8", "--quiet"]
    rc = main(["fleet", str(synth.manifest), *argv])
    assert rc == 0
    doc = json.loads(js.read_text())
    assert doc["summary"]["machines"] == 20 and doc["summary"]["records"] == 40
    assert {m["name"] for m in doc["machines"] if m["flagged"]} == set(fl.flagged)
    m0 = doc["machines"][0]
    assert set(m0["records"][0]) >= {"file", "converged", "loss", "parameters"}
    assert set(m0["drift"][0]) >= {"path", "from", "to", "change", "std", "significant"}
    with open(out / "fleet.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 40
    row = next(r for r in table if r["machine"] == fl.machines[3].name and r["record"] == "1")
    assert float(row["bearing.upper.kxx"]) == pytest.approx(fl.machines[3].records[1].values[0], rel=1e-9)
    assert png.stat().st_size > 1000
    from rotorjax.identify._fleet_report import parquet_available

    if parquet_available():  # pyarrow is optional: the CSV is the table everywhere
        import pyarrow.parquet as pq

        pt = pq.read_table(out / "fleet.parquet").to_pylist()
        assert len(pt) == 40 and pt[7]["bearing.upper.kyy"] == pytest.approx(float(table[7]["bearing.upper.kyy"]))
    assert len(list((out / "chunks").glob("*.json"))) == 3  # 20 machines, chunks of 8
    capsys.readouterr()
    # nothing a user wrote is overwritten: --json, and an --out with results (without --resume)
    for argv in (["--json", str(js)], ["--out", str(out)]):
        assert main(["fleet", str(synth.manifest), "--quiet", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ("exists" in err or "holds the results" in err), err


def test_resume_fits_only_the_missing_machines(synth, fitted, tmp_path):
    fl, out = fitted
    again = tmp_path / "again"
    shutil.copytree(out, again)
    chunks = sorted((again / "chunks").glob("*.json"))
    assert len(chunks) == 3  # chunks of 8
    gone = json.loads(chunks[1].read_text())["machines"]
    chunks[1].unlink()
    with pytest.raises(FleetError, match="holds the results"):
        fleet(synth.manifest, out=again, chunk=8)
    fl2 = fleet(synth.manifest, out=again, chunk=8, resume=True)
    assert fl2.resumed == 20 - len(gone) and len(gone) == 8
    for a, b in zip(fl.machines, fl2.machines):
        assert a.name == b.name and a.flagged == b.flagged
        for ra, rb in zip(a.records, b.records):
            assert rb.values == pytest.approx(ra.values, rel=1e-9)
    # the refitted chunk is written after the kept ones, which stay as they were
    assert sorted(f.name for f in (again / "chunks").glob("*.json")) == ["0000.json", "0002.json", "0003.json"]
    assert (again / "chunks" / "0002.json").read_text() == (out / "chunks" / "0002.json").read_text()


def _write(p: Path, text: str) -> Path:
    p.write_text(text, encoding="utf-8")
    return p


def test_bad_manifests_are_one_line(synth, tmp_path):
    rel = str(TEMPLATE)
    cases = {
        "no study": ('[[machine]]\nname = "a"\nrecords = ["x.csv"]\n', "study"),
        "no machines": (f'study = "{rel}"\n', "[[machine]]"),
        "twice": (
            f'study = "{rel}"\n[[machine]]\nname = "a"\nrecords = [{{x = "1", y = "2"}}]\n'
            '[[machine]]\nname = "a"\nrecords = [{x = "1", y = "2"}]\n',
            "two machines named 'a'",
        ),
        "plain record": (f'study = "{rel}"\n[[machine]]\nname = "a"\nrecords = ["x.csv"]\n', "{record.KEY}"),
        "missing key": (f'study = "{rel}"\n[[machine]]\nname = "a"\nrecords = [{{x = "1"}}]\n', "{record.y}"),
        "no records": (f'study = "{rel}"\n[[machine]]\nname = "a"\nrecords = []\n', "non-empty list"),
        "missing template": ('study = "nope.toml"\n[[machine]]\nname = "a"\nrecords = ["x"]\n', "no such study"),
    }
    for name, (text, needle) in cases.items():
        with pytest.raises(FleetError) as e:
            fleet(_write(tmp_path / f"{name}.toml", text))
        msg = str(e.value)
        assert needle in msg and "\n" not in msg, (name, msg)
    with pytest.raises(FleetError, match="--study"):
        fleet(_write(tmp_path / "m.csv", "machine,date,file.x,file.y\na,2026-01-01,1,2\n"))
    with pytest.raises(FleetError, match=r"file\.x,file\.y"):
        fleet(_write(tmp_path / "n.csv", "machine,date,file\na,2026-01-01,1\n"), study=TEMPLATE)
    assert main(["fleet", str(tmp_path / "no machines.toml")]) == 2


def test_bad_records_fail_alone_and_csv_manifest(synth, fitted, tmp_path, capsys):
    fl, _ = fitted
    base = synth.manifest.parent
    tables = __import__("tomllib").loads(synth.manifest.read_text())
    good = tables["machine"][:2]
    bad_csv = _write(tmp_path / "bad.csv", "rpm,amplitude,phase_deg\n100,abc,0\n")
    lines = ["machine,date,file.x,file.y"]
    for m in good:  # dates out of order: the records are sorted by date
        for k, rec in reversed(list(enumerate(m["records"]))):
            lines.append(f"{m['name']},2026-0{k + 1}-01,{base / rec['x']},{base / rec['y']}")
    lines.append(f"BAD,2026-01-01,{tmp_path / 'missing_x.csv'},{base / good[0]['records'][0]['y']}")
    lines.append(f"BAD,2026-02-01,{bad_csv},{base / good[0]['records'][0]['y']}")
    man = _write(tmp_path / "fleet.csv", "\n".join(lines) + "\n")
    got = fleet(man, study=TEMPLATE)
    by = {m.name: m for m in got.machines}
    ref = {m.name: m for m in fl.machines}
    for m in good:
        for a, b in zip(by[m["name"]].records, ref[m["name"]].records):
            assert a.converged and a.values == pytest.approx(b.values, rel=1e-7)
    bad = by["BAD"].records
    assert [r.converged for r in bad] == [False, False] and all(r.failed for r in bad)
    assert "no such file" in bad[0].reason and "\n" not in bad[0].reason
    assert "not a number: 'abc'" in bad[1].reason and "\n" not in bad[1].reason
    assert by["BAD"].drift == () and not by["BAD"].flagged
    rc = main(["fleet", str(man), "--study", str(TEMPLATE), "--quiet"])
    assert rc == 1
    text = capsys.readouterr().out
    assert "BAD record 0: " in text and "BAD record 1: " in text


def test_ray_engine_without_ray_is_one_line(synth, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main(["fleet", str(synth.manifest), "--engine", "ray", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install -e ".[ray]"' in err


class _KillOnce:
    """Kills its worker process at the first call for chunk 1 (a marker file remembers)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __call__(self, number):
        import os

        if number == 1 and not os.path.exists(self.marker):
            open(self.marker, "w").close()
            os._exit(1)


def test_ray_same_table_and_a_killed_worker_loses_nothing(synth, fitted, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is an optional extra (pip install -e '.[ray]')")
    import sys

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    fl, _ = fitted
    tables = __import__("tomllib").loads(synth.manifest.read_text())
    sub = dict(tables, machine=tables["machine"][:4])
    man = synth.manifest.parent / "four.toml"
    lines = [f'study = "{tables["study"]}"']
    for m in sub["machine"]:
        recs = ", ".join("{" + f'x = "{r["x"]}", y = "{r["y"]}"' + "}" for r in m["records"])
        lines.append(f'[[machine]]\nname = "{m["name"]}"\nrecords = [{recs}]')
    man.write_text("\n".join(lines) + "\n")
    marker = tmp_path / "killed"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got = fleet(man, engine="ray", chunk=2, out=tmp_path / "o", _hook=_KillOnce(marker))
    finally:
        ray.shutdown()
    assert marker.exists()  # a worker was killed, and its chunk retried
    assert len(list((tmp_path / "o" / "chunks").glob("*.json"))) == 2
    ref = {m.name: m for m in fl.machines}
    assert [m.name for m in got.machines] == [m["name"] for m in sub["machine"]]
    for m in got.machines:
        for a, b in zip(m.records, ref[m.name].records):
            assert a.converged == b.converged and a.values == pytest.approx(b.values, rel=1e-9)
            assert a.std == pytest.approx(b.std, rel=1e-6)
        assert m.flagged == ref[m.name].flagged
