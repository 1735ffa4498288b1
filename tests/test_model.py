"""The model description: the embedded ACWW model against the paper's Table 1, and every kind
of bad input rejected with a one-line ModelError naming the field and the value."""

import copy
import math
import re

import numpy as np
import pytest

import rotorjax as rj
from rotorjax import ModelError, RotorjaxError

# ---------------------------------------------------------------------------------- Table 1
# Zachwieja, ACWW 1000 paper, Table 1, "substitute model" column (kg, kg mm^2 as printed)
TABLE_1 = {
    "coupling": {"m": 20.43, "Jxx": 1.491e5, "Jyy": 1.491e5, "Jzz": 2.808e5},
    "separator": {"m": 202.60, "Jxx": 1.995e7, "Jyy": 1.995e7, "Jzz": 2.483e7},
}
KG_MM2 = 1e-6  # kg m^2 per kg mm^2


def test_acww_disks_equal_table_1(acww):
    disks = {d.name: d for d in acww.disks}
    assert set(disks) == set(TABLE_1)
    for name, t in TABLE_1.items():
        d = disks[name]
        assert float(d.mass) == pytest.approx(t["m"], rel=1e-12)
        assert t["Jxx"] == t["Jyy"]  # axisymmetric: one diametral inertia
        assert float(d.Id) == pytest.approx(t["Jxx"] * KG_MM2, rel=1e-12)
        assert float(d.Ip) == pytest.approx(t["Jzz"] * KG_MM2, rel=1e-12)
    # shaft 70 mm x 1200 mm, coupling at the top node, separator at the free end
    pos = np.asarray(acww.node_positions())
    assert pos[-1] == pytest.approx(1.2, rel=1e-14)
    assert all(float(s.od) == 0.070 for s in acww.sections)
    assert pos[disks["coupling"].node] == 0.0 and pos[disks["separator"].node] == pytest.approx(1.2, rel=1e-14)
    assert acww.beam == "rayleigh" and acww.structure == "isotropic" and acww.n_elements == 24


# ---------------------------------------------------------------------------------- TOML writing
def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else ("-inf" if v == -math.inf else repr(v)))
    return repr(v)


def to_toml(data: dict) -> str:
    """Serialise the model dict (scalars, [material.X] tables, [[arrays]] of tables)."""
    lines = [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list))]
    for key, v in data.items():
        if isinstance(v, dict):
            for name, table in v.items():
                lines.append(f"[{key}.{name}]")
                lines += [f"{k} = {_value(x)}" for k, x in table.items()]
        elif isinstance(v, list):
            for table in v:
                lines.append(f"[[{key}]]")
                lines += [f"{k} = {_value(x)}" for k, x in table.items()]
    return "\n".join(lines) + "\n"


BASE = {
    "name": "test rotor",
    "beam": "rayleigh",
    "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
    "shaft": [
        {"length": 0.3, "od": 0.07, "id": 0.0, "material": "steel", "elements": 6},  # nodes every 0.05 m
        {"length": 0.4, "od": 0.05, "material": "steel", "elements": 4},  # then every 0.1 m
    ],
    "disk": [
        {"name": "coupling", "at": 0.0, "mass": 20.0, "Id": 0.15, "Ip": 0.28},
        {"name": "wheel", "at": 0.7, "mass": 50.0, "Id": 1.0, "Ip": 1.8},
    ],
    "bearing": [
        {"name": "upper", "at": 0.1, "kxx": 1e8, "kyy": 1e8},
        {"name": "lower", "at": 0.3, "kxx": 1e8, "kyy": 1e8},
    ],
}


def mutated(path, value=None, *, delete=False, rename=None):
    """BASE with one item changed: path like ("shaft", 0, "length")."""
    d = copy.deepcopy(BASE)
    obj = d
    for p in path[:-1]:
        obj = obj[p]
    if delete:
        del obj[path[-1]]
    elif rename:
        obj[rename] = obj.pop(path[-1])
    else:
        obj[path[-1]] = value
    return d


# (id, model dict or raw text, substrings the message must contain)
BAD = [
    ("unknown key (typo)", mutated(("shaft", 0, "length"), rename="lenght"), ["shaft[0]", "'lenght'", "length"]),
    ("unknown top-level key", mutated(("bearings",), [{"at": 0.1}]), ["'bearings'", "bearing"]),
    ("missing od", mutated(("shaft", 1, "od"), delete=True), ["shaft[1].od", "missing"]),
    ("missing E", mutated(("material", "steel", "E"), delete=True), ["material.steel.E", "missing"]),
    ("missing disk mass", mutated(("disk", 0, "mass"), delete=True), ["disk[0].mass", "missing"]),
    ("missing bearing position", mutated(("bearing", 1, "at"), delete=True), ["bearing[1].at", "missing"]),
    ("no shaft", mutated(("shaft",), delete=True), ["shaft", "missing"]),
    ("no material", mutated(("material",), delete=True), ["material", "missing"]),
    ("negative length", mutated(("shaft", 0, "length"), -0.3), ["shaft[0].length", "-0.3"]),
    ("zero length", mutated(("shaft", 1, "length"), 0.0), ["shaft[1].length", "0.0"]),
    ("zero diameter", mutated(("shaft", 0, "od"), 0.0), ["shaft[0].od", "0.0"]),
    ("negative diameter", mutated(("shaft", 1, "od"), -0.05), ["shaft[1].od", "-0.05"]),
    ("negative inner diameter", mutated(("shaft", 0, "id"), -0.01), ["shaft[0].id", "-0.01"]),
    ("zero density", mutated(("material", "steel", "rho"), 0.0), ["material.steel.rho", "0.0"]),
    ("negative modulus", mutated(("material", "steel", "E"), -2.1e11), ["material.steel.E", "-210000000000.0"]),
    ("zero modulus", mutated(("material", "steel", "E"), 0), ["material.steel.E", "0"]),
    ("Poisson ratio out of range", mutated(("material", "steel", "nu"), 0.7), ["material.steel.nu", "0.7"]),
    ("id equal to od", mutated(("shaft", 0, "id"), 0.07), ["shaft[0].id", "0.07"]),
    ("id larger than od", mutated(("shaft", 1, "id"), 0.06), ["shaft[1].id", "0.06", "0.05"]),
    ("disk off the shaft", mutated(("disk", 1, "at"), 0.9), ["disk[1].at", "0.9", "off the shaft"]),
    (
        "disk not on a node",
        mutated(("disk", 1, "at"), 0.42),
        ["disk[1].at", "0.42", "nodes are 7 at 0.4 m and 8 at 0.5 m"],
    ),
    ("bearing off the shaft", mutated(("bearing", 0, "at"), -0.1), ["bearing[0].at", "-0.1", "off the shaft"]),
    (
        "bearing not on a node",
        mutated(("bearing", 0, "at"), 0.12),
        ["bearing[0].at", "0.12", "nodes are 2 at 0.1 m and 3 at 0.15 m"],
    ),
    ("two disks with one name", mutated(("disk", 1, "name"), "coupling"), ["disk[1].name", "'coupling'"]),
    ("two bearings with one name", mutated(("bearing", 1, "name"), "upper"), ["bearing[1].name", "'upper'"]),
    ("NaN modulus", mutated(("material", "steel", "E"), math.nan), ["material.steel.E", "nan"]),
    ("inf length", mutated(("shaft", 0, "length"), math.inf), ["shaft[0].length", "inf"]),
    ("NaN bearing stiffness", mutated(("bearing", 0, "kxx"), math.nan), ["bearing[0].kxx", "nan"]),
    ("inf disk inertia", mutated(("disk", 0, "Ip"), math.inf), ["disk[0].Ip", "inf"]),
    ("negative disk mass", mutated(("disk", 0, "mass"), -20.0), ["disk[0].mass", "-20.0"]),
    ("negative bearing stiffness", mutated(("bearing", 1, "kyy"), -1e8), ["bearing[1].kyy", "-1"]),
    ("zero elements", mutated(("shaft", 0, "elements"), 0), ["shaft[0].elements", "0"]),
    ("fractional elements", mutated(("shaft", 0, "elements"), 2.5), ["shaft[0].elements", "2.5"]),
    ("unknown material", mutated(("shaft", 1, "material"), "stell"), ["shaft[1].material", "'stell'", "steel"]),
    ("number as text", mutated(("disk", 1, "mass"), "50"), ["disk[1].mass", "'50'"]),
    ("unknown beam theory", mutated(("beam",), "euler"), ["beam", "'euler'"]),
    ("no supports", mutated(("bearing",), []), ["bearing", "not supported", "found 0"]),
    ("one support", mutated(("bearing",), BASE["bearing"][:1]), ["bearing", "not supported", "found 1"]),
    ("supported in x only", mutated(("bearing", 1, "kyy"), 0.0), ["bearing", "not supported in y", "found 1"]),
    ("not TOML", 'name = "x"\n[[shaft]\nlength = = 1\n', ["not a valid TOML"]),
    ("not text", b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", ["not a valid TOML"]),
]
BAD_IDS = [b[0] for b in BAD]


def write_model(tmp_path, model, name="model.toml"):
    p = tmp_path / name
    if isinstance(model, bytes):
        p.write_bytes(model)
    else:
        p.write_text(model if isinstance(model, str) else to_toml(model), encoding="utf-8")
    return p


def check_message(msg, expected):
    assert "\n" not in msg.strip() and msg.strip(), msg
    for s in expected:
        assert s in msg, (s, msg)


def test_base_model_is_valid(tmp_path):
    r = rj.load_model(write_model(tmp_path, BASE))
    assert r.n_elements == 10 and r.structure == "isotropic"
    assert [d.node for d in r.disks] == [0, 10] and [b.node for b in r.bearings] == [2, 6]
    np.testing.assert_allclose(np.asarray(r.node_positions())[[2, 6, 10]], [0.1, 0.3, 0.7], rtol=1e-14)


@pytest.mark.parametrize("case, model, expected", BAD, ids=BAD_IDS)
def test_bad_model_raises_one_line_model_error(tmp_path, case, model, expected):
    path = write_model(tmp_path, model)
    with pytest.raises(ModelError) as exc:
        rj.load_model(path)
    assert isinstance(exc.value, RotorjaxError) and isinstance(exc.value, ValueError)
    check_message(str(exc.value), expected)
    if not isinstance(model, (str, bytes)):  # the dict API gives the same message
        with pytest.raises(ModelError) as exc2:
            rj.rotor_from_dict(copy.deepcopy(model), source=path.name)
        assert str(exc2.value) == str(exc.value)


def test_missing_file_and_unknown_example(tmp_path):
    with pytest.raises(ModelError, match=r"no such file or embedded example: '.*nope\.toml'.*acww1000"):
        rj.load_model(tmp_path / "nope.toml")
    with pytest.raises(ModelError, match="acww1001"):
        rj.load_model("acww1001")


def test_node_tolerance_accepts_rounding_only(tmp_path):
    """A position within float rounding of a node is on it; a micrometre off is not."""
    ok = rj.load_model(write_model(tmp_path, mutated(("disk", 1, "at"), 0.1 + 0.2 + 0.4)))  # 0.7000000000000001
    assert ok.disks[1].node == 10
    with pytest.raises(ModelError, match=re.escape("disk[1].at: 0.699999 m is not on a node")):
        rj.load_model(write_model(tmp_path, mutated(("disk", 1, "at"), 0.699999)))


def test_value_paths_and_replace(acww):
    paths = rj.value_paths(acww)
    assert "bearing.lower.kxx" in paths and "disk.separator.Ip" in paths and "shaft.0.od" in paths
    r = rj.replace_values(acww, {"bearing.lower.kxx": 2e8})
    assert r.structure == "hermitian" and acww.structure == "isotropic"  # pure: the original is unchanged
    assert float(rj.get_value(r, "bearing.lower.kxx")) == 2e8 and float(rj.get_value(acww, "bearing.lower.kxx")) == 1e8
    for bad, msg in [
        ("bearing.lowr.kxx", "no bearing 'lowr'; bearings: upper, lower"),
        ("disk.separator.J", "unknown field 'J'"),
        ("kxx", "not of the form"),
    ]:
        with pytest.raises(ModelError, match=re.escape(msg)):
            rj.get_value(acww, bad)
