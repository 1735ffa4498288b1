"""ROSS 3.x model files read in (`rotorjax.from_ross`, `rotorjax convert`): parity with ROSS's
own modal results on its `rotor_example()` (lateral modes of its 6-DOF model), on that rotor with a
bearing in a housing (point mass at a link node on its own springs and dampers) and with a conical
shaft, and on its `compressor_example()` (layered shaft elements, bearings and seals with speed
tables); one clear error for what cannot be represented, no overwrite without --force."""

import dataclasses
import json
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_cli import one_line_error, run

import rotorjax as rj
from rotorjax.ross_import import ross_model_dict

DATA_DIR = Path(__file__).parent / "data"
REF = json.loads((DATA_DIR / "ross_import.json").read_text())
EXAMPLE = DATA_DIR / "ross_rotor_example.toml"
COMPRESSOR = DATA_DIR / "ross_compressor_example.toml"
HOUSING = DATA_DIR / "ross_housing_example.toml"
TAPERED = DATA_DIR / "ross_tapered_example.toml"

#: a conversion with speed tables says once that they extrapolate linearly (asserted below)
pytestmark = pytest.mark.filterwarnings("ignore:.*converted with extrapolation")

#: the import's parity with ROSS's own lateral modes, as docs/model-format.md states it
FREQUENCY_RTOL = 1e-9
DAMPING_ATOL = 1e-9
LOG_DEC_ATOL = 1e-9


def test_rotor_example_matches_ross():
    r = rj.from_ross(EXAMPLE)
    assert r.beam == "timoshenko" and r.n_elements == 6 and len(r.disks) == 2 and len(r.bearings) == 2
    assert r.structure == "hermitian"  # kxx 1e6, kyy 0.8e6, undamped
    _check_against_ross(r, "rotor_example")


def _check_against_ross(rotor, name):
    """rotorjax's modes of `rotor` against ROSS's lateral modes of model `name` at each speed."""
    for ref in REF["models"][name]["modes"]:
        n = len(ref["frequency_hz"])
        m = rj.modes(rotor, ref["rpm"], count=n)
        # the tolerances docs/model-format.md states (measured: about 2e-12; ROSS's numbers are
        # stored to full precision in tests/data/ross_import.json)
        np.testing.assert_allclose(m.frequency_hz, ref["frequency_hz"], rtol=FREQUENCY_RTOL)
        np.testing.assert_allclose(m.damping_ratio, ref["damping_ratio"], atol=DAMPING_ATOL)
        np.testing.assert_allclose(m.log_decrement, ref["log_dec"], atol=LOG_DEC_ATOL)


def test_housing_example_matches_ross():
    """ROSS's rotor_example with the bearing at node 0 linked (n_link) to a point mass (mx 12, my
    15 kg) on springs and dampers to the ground, both bearings damped: the housing is read in
    and ROSS's lateral modes are reproduced (measured: frequencies 1.7e-12 relative, damping
    ratios 1.8e-13, log decrements 1.2e-12)."""
    r = rj.from_ross(HOUSING)
    assert r.structure == "general" and len(r.bearings) == 2 and len(r.housings) == 1
    h = r.housings[0]
    assert (h.name, h.mx, h.my, h.kxx, h.kyy, h.cxx, h.cyy) == ("housing", 12.0, 15.0, 5e6, 7e6, 400.0, 300.0)
    assert [b.housing for b in r.bearings] == ["housing", ""]
    _check_against_ross(r, "housing_example")


@pytest.mark.parametrize(
    "change, element, match",
    [
        (
            lambda d: d["BearingElement_upper"].update(n_link=3),
            "BearingElement_upper",
            "linked to shaft node 3 \\(coaxial",
        ),
        (lambda d: d.pop("PointMass_housing"), "BearingElement_upper", "linked to node 7, which has 0 point masses"),
        (
            lambda d: d.pop("BearingElement_housing springs"),
            "BearingElement_upper",
            "which has 0 supports to the ground",
        ),
        (lambda d: d["PointMass_housing"].update(n=2), "PointMass_housing", "a point mass on shaft node 2"),
        (
            lambda d: d["BearingElement_housing springs"].update(speed=[10.0, 20.0], kxx=[1e6, 2e6]),
            "BearingElement_housing springs",
            "tabulated over speed",
        ),
        (
            lambda d: d["BearingElement_upper"].pop("n_link"),
            "PointMass_housing",
            "a point mass at node 7 that no bearing",
        ),
    ],
)
def test_unrepresentable_housings_name_the_element(change, element, match):
    data = tomllib.loads(HOUSING.read_text())
    change(data)
    with pytest.raises(rj.ModelError, match=match) as exc:
        ross_model_dict(data, source="h.toml")
    assert "\n" not in str(exc.value) and f"'{element}'" in str(exc.value), str(exc.value)


def test_housing_converts_to_a_model_file(tmp_path):
    out = tmp_path / "h.toml"
    assert rj.ross_import.convert(HOUSING, out)["housing"][0]["name"] == "housing"
    text = out.read_text()
    assert text.index("[[housing]]") < text.index("[[bearing]]") and 'housing = "housing"' in text
    a, b = rj.load_model(str(out)), rj.from_ross(HOUSING)
    np.testing.assert_array_equal(rj.modes(a, 3000.0, count=8).frequency_hz, rj.modes(b, 3000.0, count=8).frequency_hz)


def test_damped_variant_keeps_damping_ratios():
    data = tomllib.loads(EXAMPLE.read_text())
    for key in data:
        if key.startswith("BearingElement"):
            data[key]["cxx"] = [200.0]
            data[key]["cyy"] = [150.0]
            data[key]["kxy"] = [1e4]
    model = ross_model_dict(data, source="damped")
    assert [b["cxx"] for b in model["bearing"]] == [200.0, 200.0]
    assert rj.rotor_from_dict(model).structure == "general"


def test_speed_table_becomes_a_bearing_table():
    data = tomllib.loads(EXAMPLE.read_text())
    data["BearingElement_Bearing 0"].update(speed=[100.0, 200.0, 400.0], kxx=[1e6, 1.5e6, 2e6], cxx=[10.0])
    model = ross_model_dict(data, source="x.toml")
    b = model["bearing"][0]
    np.testing.assert_allclose(b["rpm"], np.array([100.0, 200.0, 400.0]) * 30 / np.pi, rtol=1e-15)
    assert b["kxx"] == [1e6, 1.5e6, 2e6] and b["cxx"] == 10.0 and b["interpolation"] == "pchip"
    assert rj.rotor_from_dict(model).speed_dependent


def test_tapered_example_matches_ross():
    """ROSS's rotor_example with every element conical (od 0.05 -> 0.035 m, bore 0 -> 0.012 m along
    the shaft; Timoshenko): each becomes a tapered section of one element (`od_end`, `id_end`) and
    ROSS's lateral modes are reproduced (measured: frequencies 1.0e-12 relative, damping ratios
    5.6e-14; the model is undamped, so these are round-off about 0)."""
    r = rj.from_ross(TAPERED)
    assert r.beam == "timoshenko" and r.is_tapered and r.n_elements == 6
    s = r.sections[0]
    assert (s.od, s.id, s.od_end, s.id_end) == (0.05, 0.0, 0.0475, 0.002)
    _check_against_ross(r, "tapered_example")


# the seals' tables start at 418.8790204788 rad/s, 2e-11 above 4000 rpm: held end values, warned
@pytest.mark.filterwarnings("ignore:bearing 'Seal_.*end values held")
def test_compressor_example_matches_ross():
    """ROSS's compressor_example: 91 Timoshenko elements over 55 node pairs (36 of them layered:
    sleeves and impeller bores over the shaft, up to three elements between the same nodes), 7
    disks, 2 bearings and 12 seals with speed tables (pchip), damped and cross-coupled. Layers
    become `Section.layers`; ROSS's lateral modes at 4000, 7000 and 10000 rpm are reproduced
    (measured: frequencies 2.3e-12 relative, damping ratios 1.2e-12, log decrements 1.6e-11).
    ROSS lists under-damped modes only: the overdamped ones rotorjax reports at 0 Hz (4 at
    4000 rpm, damping ratio 1) are left out of the comparison. The tables start at 2000-4000 rpm
    and end at 11000-20000 rpm: at 0, 1000 and 14000 rpm ROSS extrapolates linearly from the
    end slopes, and so does the converted model (`extrapolation = "linear"`); with the end values
    held instead, the frequencies at 0 rpm are off by a factor of ~2 (measured 0.998 relative)."""
    r = rj.from_ross(COMPRESSOR)
    assert r.beam == "timoshenko" and r.n_elements == 55 and r.structure == "general" and r.speed_dependent
    assert len(r.disks) == 7 and len(r.bearings) == 14
    assert sum(len(s.layers) for s in r.sections) == 91 - 55
    for ref in REF["models"]["compressor_example"]["modes"]:
        n = len(ref["frequency_hz"])
        m = rj.modes(r, ref["rpm"], count=n + 8)
        under = np.asarray(m.frequency_hz) > 0
        assert np.all(np.asarray(m.damping_ratio)[~under] == 1.0)
        np.testing.assert_allclose(np.asarray(m.frequency_hz)[under][:n], ref["frequency_hz"], rtol=FREQUENCY_RTOL)
        np.testing.assert_allclose(np.asarray(m.damping_ratio)[under][:n], ref["damping_ratio"], atol=DAMPING_ATOL)
        np.testing.assert_allclose(np.asarray(m.log_decrement)[under][:n], ref["log_dec"], atol=LOG_DEC_ATOL)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d, k: d[k].update(frequency=[100.0, 200.0], kxx=[1e6, 2e6]), "tabulated against frequency"),
        (lambda d, k: d[k].update(speed=[100.0, 200.0], kxx=[1e6, 2e6, 3e6]), "kxx has 3 values for 2 table speeds"),
        (lambda d, k: d[k].update(n_link=7), "linked to node 7"),
        (lambda d, k: d[k].update(mxx=[3.0]), "mass coefficient mxx"),
    ],
)
def test_unrepresentable_bearings_name_the_element(change, match):
    data = tomllib.loads(EXAMPLE.read_text())
    change(data, "BearingElement_Bearing 0")
    with pytest.raises(rj.ModelError, match=match) as exc:
        ross_model_dict(data, source="x.toml")
    assert "'BearingElement_Bearing 0'" in str(exc.value)


def test_other_elements_and_shafts_name_the_element():
    data = tomllib.loads(EXAMPLE.read_text())
    data["MagneticBearingElement_AMB 0"] = {"n": 3}
    with pytest.raises(rj.ModelError, match="MagneticBearingElement is not representable"):
        ross_model_dict(data, source="x.toml")
    data = tomllib.loads(COMPRESSOR.read_text())
    data["ShaftElement_ShaftElement 9"]["odr"] = 0.15  # a conical layer at node 8
    with pytest.raises(rj.ModelError, match="'ShaftElement_ShaftElement 9': tapered layered element"):
        ross_model_dict(data, source="x.toml")
    with pytest.raises(rj.ModelError, match="not a ROSS rotor file"):
        ross_model_dict({"name": "rotorjax model"}, source="x.toml")
    data = tomllib.loads(COMPRESSOR.read_text())
    data["ShaftElement_ShaftElement 9"]["L"] *= 1.5  # layered with element 8 at node 8
    with pytest.raises(rj.ModelError, match=r"'ShaftElement_ShaftElement 9': layered with .* another length"):
        ross_model_dict(data, source="x.toml")


def test_cli_convert(capsys, tmp_path):
    out_file = tmp_path / "example.toml"
    code, out, err = run(capsys, "convert", str(EXAMPLE), str(out_file))
    assert code == 0 and err == "" and "6 shaft elements" in out
    r = rj.load_model(str(out_file))
    ref = rj.from_ross(EXAMPLE)
    np.testing.assert_allclose(rj.modes(r, 3000.0).frequency_hz, rj.modes(ref, 3000.0).frequency_hz, rtol=1e-14)
    before = out_file.read_text()
    one_line_error(*run(capsys, "convert", str(EXAMPLE), str(out_file)), "exists", "--force")
    assert out_file.read_text() == before
    code, _, err = run(capsys, "convert", str(EXAMPLE), str(out_file), "--force")
    assert code == 0, err
    # layered elements and speed tables survive the round trip through the TOML file
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        code, _, err = run(capsys, "convert", str(COMPRESSOR), str(tmp_path / "c.toml"))
    assert code == 0 and err.count("\n") == 1, err  # the extrapolation warning, one line
    assert err.startswith("rotorjax convert: warning: ross_compressor_example.toml: 14 bearing/seal table(s)"), err
    c, ref = rj.load_model(str(tmp_path / "c.toml")), rj.from_ross(COMPRESSOR)
    assert [s.layers for s in c.sections] == [s.layers for s in ref.sections]
    np.testing.assert_allclose(rj.modes(c, 7000.0).frequency_hz, rj.modes(ref, 7000.0).frequency_hz, rtol=1e-14)
    one_line_error(*run(capsys, "convert", str(tmp_path / "missing.toml"), str(tmp_path / "d.toml")), "no such file")


def test_compressor_tables_extrapolate_as_ross_and_say_so_once():
    """The conversion writes `extrapolation = "linear"` into every table and warns once; holding
    the end values instead (rotorjax's native default) moves the modes at 0 rpm, where ROSS's
    reference is, by tens of percent: the option is what makes the 0 rpm parity."""
    with pytest.warns(UserWarning, match='14 bearing/seal table.*extrapolation = "linear"') as record:
        r = rj.from_ross(COMPRESSOR)
    assert len([w for w in record if "extrapolation" in str(w.message)]) == 1
    assert {b.extrapolation for b in r.bearings} == {"linear"}
    ref = next(m for m in REF["models"]["compressor_example"]["modes"] if m["rpm"] == 0.0)
    held = r.with_supports({"bearing": [dataclasses.replace(b, extrapolation="hold") for b in r.bearings]})
    with pytest.warns(UserWarning, match="end values held"):
        f = np.asarray(rj.modes(held, 0.0, count=14).frequency_hz)
    assert np.max(np.abs(f[f > 0][:6] / ref["frequency_hz"] - 1)) > 0.1


def _as_ross2(data, *, keep_version=False):
    """A ROSS 2.x file of the same rotor: bearing tables keyed `frequency` (2.x's rotor speed),
    no `interpolation` key (2.x had none), kyy/cyy left out where they equal kxx/cxx (2.x's None
    defaults, which its TOML writer drops), and no `ross_version` (2.0-2.2 wrote none)."""
    out = {}
    for key, t in data.items():
        if isinstance(t, dict) and key.split("_", 1)[0] in ("BearingElement", "SealElement"):
            t = {("frequency" if k == "speed" else k): v for k, v in t.items() if k != "interpolation"}
            for y, x in (("kyy", "kxx"), ("cyy", "cxx")):
                if t.get(y) == t.get(x):
                    t.pop(y)
        out[key] = t
    if keep_version:
        out["ross_version"] = "2.3.0"
    else:
        out.pop("ross_version")
    return out


@pytest.mark.parametrize("keep_version", [False, True])
def test_ross2_files_read_as_ross3(keep_version):
    data = tomllib.loads(COMPRESSOR.read_text())
    three = ross_model_dict(data, source="c3.toml")
    with pytest.warns(UserWarning, match="ROSS 2.x interpolated them with a cubic smoothing spline"):
        two = ross_model_dict(_as_ross2(data, keep_version=keep_version), source="c2.toml")
    assert sum(1 for b in two["bearing"] if b.get("kyy") is not None) == len(three["bearing"])
    strip = lambda m: {k: v for k, v in m.items() if k != "name"}
    assert strip(two) == strip(three)  # kyy = kxx, cyy = cxx where left out; tables over speed


def test_ross_versions_and_defaults():
    data = tomllib.loads(EXAMPLE.read_text())
    with pytest.raises(rj.ModelError, match=re.escape("ROSS 2.x and 3.x are read, got '1.5.0'")):
        ross_model_dict({**data, "ross_version": "1.5.0"}, source="x.toml")
    with pytest.raises(rj.ModelError, match="not a ROSS rotor file"):
        ross_model_dict({"parameters": {}}, source="x.toml")
    b = dict(data["BearingElement_Bearing 0"])
    b.pop("kyy"), b.pop("cyy")
    model = ross_model_dict({**data, "BearingElement_Bearing 0": b}, source="x.toml")
    assert model["bearing"][0]["kyy"] == model["bearing"][0]["kxx"] == _scalar1(data["BearingElement_Bearing 0"]["kxx"])


def _scalar1(v):
    return float(v[0] if isinstance(v, list) else v)
