"""Build a validated `Rotor` from a dict (the TOML model format) or a model file."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from .._errors import ModelError
from .._validate import check_keys, node_on_shaft, number
from ._fields import BEARING_FIELD_TABLE, DISK_FIELDS, HOUSING_FIELD_TABLE, SECTION_FIELDS, TABLE_SPEED, field
from ._rotor import (
    BEAM_THEORIES,
    BEARING_FIELDS,
    Disk,
    Layer,
    Material,
    Rotor,
    Section,
    support_structure,
)
from ._supports import INTERPOLATIONS, Bearing, Housing

_TOP_KEYS = ("name", "beam", "material", "shaft", "disk", "housing", "bearing")
_MATERIAL_KEYS = ("E", "rho", "nu", "G")
_SHAFT_KEYS = ("length", "od", "id", "od_end", "id_end", "material", "elements", "layers")
_LAYER_KEYS = ("od", "id", "material")
_DISK_KEYS = ("name", "at", "mass", "Id", "Ip")
_BEARING_KEYS = ("name", "at", "housing", "rpm", "interpolation", *BEARING_FIELDS)
_HOUSING_KEYS = ("name", *(f.name for f in HOUSING_FIELD_TABLE))


def _check_keys(table, allowed, where):
    check_keys(table, allowed, where, ModelError)


def _number(table, key, where, **kw):
    return number(table, key, where, ModelError, **kw)


def _field(table, f, where, *, required=True, default=None):
    """`table[f.name]` as a number checked against the `Field` f (the one range table)."""
    value = _number(table, f.name, where, required=required, default=default)
    if value is not None and f.name in table:
        f.check(value, f"{where}.{f.name}", ModelError)
    return value


def _speed_table(table, where):
    """The bearing's table speeds (rpm) as a tuple, or () when it has none."""
    if "rpm" not in table:
        if "interpolation" in table:
            raise ModelError(f"{where}.interpolation: only for a speed table; give the table speeds 'rpm' too")
        return ()
    rpm = table["rpm"]
    if not isinstance(rpm, list) or len(rpm) < 2:
        raise ModelError(f"{where}.rpm: expected a list of at least 2 table speeds (rpm), got {rpm!r}")
    out = []
    for j, v in enumerate(rpm):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(f"{where}.rpm[{j}]: expected a number, got {v!r}")
        TABLE_SPEED.check(float(v), f"{where}.rpm[{j}]", ModelError)
        if out and not float(v) > out[-1]:
            raise ModelError(
                f"{where}.rpm[{j}]: table speeds must be strictly increasing, got {float(v):g} after {out[-1]:g}"
            )
        out.append(float(v))
    return tuple(out)


def _coefficient(table, f, where, speeds):
    """A bearing coefficient: a number, or (with table speeds) a list of their length."""
    value = table.get(f.name, 0.0)
    if isinstance(value, list):
        if not speeds:
            raise ModelError(f"{where}.{f.name}: a list of values needs the table speeds 'rpm', got {value!r}")
        if len(value) != len(speeds):
            raise ModelError(
                f"{where}.{f.name}: {len(value)} values, but the table has {len(speeds)} speeds (rpm); "
                "give one value per speed or a single number"
            )
        vals = []
        for j, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ModelError(f"{where}.{f.name}[{j}]: expected a number, got {v!r}")
            f.check(float(v), f"{where}.{f.name}[{j}]", ModelError)
            vals.append(float(v))
        return np.asarray(vals)
    return _field(table, f, where, required=False, default=0.0)


def _name(table, where, seen, kind):
    name = table.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{where}.name: expected a string, got {name!r}")
    if name:
        if name in seen:
            raise ModelError(f"{where}.name: two {kind}s named '{name}'")
        if name.isdigit():
            raise ModelError(f"{where}.name: '{name}' must not be a plain number (it would clash with indices)")
        if "." in name:
            raise ModelError(f"{where}.name: '{name}' must not contain '.'")
        seen.add(name)
    return name


def _node_at(table, where, positions):
    return node_on_shaft(positions, _number(table, "at", where), f"{where}.at", ModelError)


def _material_key(table: dict, materials: dict, where: str) -> str:
    mat = table.get("material")
    if mat is None:
        if len(materials) == 1:
            return next(iter(materials))
        raise ModelError(f"{where}.material: missing required key (several materials defined)")
    if mat not in materials:
        raise ModelError(f"{where}.material: unknown material {mat!r}; defined: {', '.join(materials)}")
    return mat


def _layers(table: dict, sf: dict, materials: dict, where: str, *, tapered: bool) -> tuple:
    """The `Layer`s of a [[shaft]] table's `layers` array (inline tables of od, id, material)."""
    given = table.get("layers", [])
    if not isinstance(given, list) or not all(isinstance(t, dict) for t in given):
        raise ModelError(f"{where}.layers: expected an array of tables {{od, id, material}}, got {given!r}")
    if given and tapered:
        raise ModelError(f"{where}.layers: layers over a tapered section are not supported")
    out = []
    for j, t in enumerate(given):
        w = f"{where}.layers[{j}]"
        _check_keys(t, _LAYER_KEYS, w)
        od = _field(t, sf["od"], w)
        idia = _field(t, sf["id"], w, required=False, default=0.0)
        if idia >= od:
            raise ModelError(f"{w}.id: inner diameter {idia} must be smaller than od {od}")
        out.append(Layer(od=od, id=idia, material=_material_key(t, materials, w)))
    return tuple(out)


def rotor_from_dict(data: dict, *, source: str = "model") -> Rotor:
    """Build and validate a rotor from the TOML model format as a dict.

    Arguments:
        data: the parsed model (format: docs/model-format.md; SI units).
        source: a name for error messages (the file name).

    Returns:
        A `Rotor` whose `structure` is derived from the bearing values.

    Raises:
        ModelError: on any malformed or physically invalid input, naming the field.
    """
    w = source
    _check_keys(data, _TOP_KEYS, w)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{w}.name: expected a string, got {name!r}")
    beam = data.get("beam", "rayleigh")
    if beam not in BEAM_THEORIES:
        raise ModelError(f"{w}.beam: must be one of {', '.join(BEAM_THEORIES)}, got {beam!r}")

    mats_in = data.get("material")
    if not mats_in:
        raise ModelError(f"{w}.material: missing required table (at least one material)")
    if not isinstance(mats_in, dict):
        raise ModelError(f"{w}.material: expected a table of materials, got {mats_in!r}")
    materials = {}
    for key, table in mats_in.items():
        where = f"{w}.material.{key}"
        _check_keys(table, _MATERIAL_KEYS, where)
        E = _number(table, "E", where, positive=True)
        rho = _number(table, "rho", where, positive=True)
        if ("nu" in table) == ("G" in table):
            raise ModelError(f"{where}: give exactly one of 'nu' or 'G'")
        if "nu" in table:
            nu = _number(table, "nu", where)
            if not -1.0 < nu < 0.5:
                raise ModelError(f"{where}.nu: must be in (-1, 0.5), got {nu}")
        else:
            G = _number(table, "G", where, positive=True)
            nu = E / (2.0 * G) - 1.0
            if not -1.0 < nu < 0.5:
                raise ModelError(f"{where}.G: implies Poisson's ratio {nu:.4g} outside (-1, 0.5), got G = {G}")
        materials[key] = Material(E=E, rho=rho, nu=nu)

    shaft_in = data.get("shaft")
    if not shaft_in:
        raise ModelError(f"{w}.shaft: missing required array of tables [[shaft]] (at least one section)")
    if not isinstance(shaft_in, list):
        raise ModelError(f"{w}.shaft: expected an array of tables [[shaft]], got {shaft_in!r}")
    sections = []
    for i, table in enumerate(shaft_in):
        where = f"{w}.shaft[{i}]"
        _check_keys(table, _SHAFT_KEYS, where)
        sf = {f.name: f for f in SECTION_FIELDS}
        length = _field(table, sf["length"], where)
        od = _field(table, sf["od"], where)
        idia = _field(table, sf["id"], where, required=False, default=0.0)
        if idia >= od:
            raise ModelError(f"{where}.id: inner diameter {idia} must be smaller than od {od}")
        od_end = _field(table, sf["od_end"], where, required=False)
        id_end = _field(table, sf["id_end"], where, required=False)
        if od_end is not None or id_end is not None:
            o2 = od if od_end is None else od_end
            i2 = idia if id_end is None else id_end
            if i2 >= o2:
                raise ModelError(f"{where}.id_end: inner diameter {i2} at the end must be smaller than od_end {o2}")
        mat = _material_key(table, materials, where)
        n = table.get("elements", 1)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ModelError(f"{where}.elements: must be an integer >= 1, got {n!r}")
        layers = _layers(table, sf, materials, where, tapered=od_end is not None or id_end is not None)
        sections.append(
            Section(
                length=length, od=od, id=idia, material=mat, elements=n, od_end=od_end, id_end=id_end, layers=layers
            )
        )

    skeleton = Rotor(materials=materials, sections=tuple(sections), disks=(), bearings=())
    positions = np.asarray(skeleton.node_positions())

    disks, seen = [], set()
    disks_in = data.get("disk", [])
    if not isinstance(disks_in, list):
        raise ModelError(f"{w}.disk: expected an array of tables [[disk]], got {disks_in!r}")
    for i, table in enumerate(disks_in):
        where = f"{w}.disk[{i}]"
        _check_keys(table, _DISK_KEYS, where)
        dname = _name(table, where, seen, "disk")
        node = _node_at(table, where, positions)
        df = {f.name: f for f in DISK_FIELDS}
        disks.append(
            Disk(
                mass=_field(table, df["mass"], where),
                Id=_field(table, df["Id"], where),
                Ip=_field(table, df["Ip"], where),
                node=node,
                name=dname,
            )
        )

    housings, seen = [], set()
    housings_in = data.get("housing", [])
    if not isinstance(housings_in, list):
        raise ModelError(f"{w}.housing: expected an array of tables [[housing]], got {housings_in!r}")
    for i, table in enumerate(housings_in):
        where = f"{w}.housing[{i}]"
        _check_keys(table, _HOUSING_KEYS, where)
        if not table.get("name"):
            raise ModelError(f"{where}.name: missing required key (bearings refer to a housing by name)")
        hname = _name(table, where, seen, "housing")
        if "mass" in table and ("mx" in table or "my" in table):
            raise ModelError(f"{where}: give either 'mass' or both 'mx' and 'my', not both forms")
        if "mass" in table:
            mx = my = _field(table, field("housing", "mass"), where)
        elif "mx" in table and "my" in table:
            mx, my = _field(table, field("housing", "mx"), where), _field(table, field("housing", "my"), where)
        else:
            raise ModelError(f"{where}.mass: missing required key (or both 'mx' and 'my')")
        vals = {f.name: _field(table, f, where, required=False, default=0.0) for f in BEARING_FIELD_TABLE}
        housings.append(Housing(mx=mx, my=my, **vals, name=hname))
    housing_names = [h.name for h in housings]

    bearings, seen = [], set()
    bearings_in = data.get("bearing", [])
    if not isinstance(bearings_in, list):
        raise ModelError(f"{w}.bearing: expected an array of tables [[bearing]], got {bearings_in!r}")
    for i, table in enumerate(bearings_in):
        where = f"{w}.bearing[{i}]"
        _check_keys(table, _BEARING_KEYS, where)
        bname = _name(table, where, seen, "bearing")
        node = _node_at(table, where, positions)
        speeds = _speed_table(table, where)
        vals = {f.name: _coefficient(table, f, where, speeds) for f in BEARING_FIELD_TABLE}
        if speeds and not any(np.ndim(v) for v in vals.values()):
            raise ModelError(f"{where}.rpm: table speeds given but no coefficient is a list of values")
        interp = table.get("interpolation", "pchip")
        if interp not in INTERPOLATIONS:
            raise ModelError(f"{where}.interpolation: must be one of {', '.join(INTERPOLATIONS)}, got {interp!r}")
        housing = table.get("housing", "")
        if not isinstance(housing, str) or (housing and housing not in housing_names):
            known = ", ".join(housing_names) or "none defined"
            raise ModelError(f"{where}.housing: unknown housing {housing!r}; housings: {known}")
        bearings.append(Bearing(**vals, node=node, name=bname, rpm=speeds, interpolation=interp, housing=housing))

    used = {b.housing for b in bearings}
    for i, h in enumerate(housings):
        if h.name not in used:
            raise ModelError(
                f"{w}.housing[{i}].name: housing {h.name!r} is not used by any bearing "
                f'(give a bearing housing = "{h.name}")'
            )
    _check_supported(bearings, housings, w)
    return Rotor(
        materials=materials,
        sections=tuple(sections),
        disks=tuple(disks),
        bearings=tuple(bearings),
        housings=tuple(housings),
        beam=beam,
        structure=support_structure(bearings, housings),
        name=name,
    )


def _check_supported(bearings, housings, where):
    """Lateral stiffness must hold the rotor in both planes: two supports at distinct nodes, with
    stiffness > 0 at every table speed (through a housing: the housing's stiffness too)."""
    grounded = {h.name: h for h in housings}

    def holds(b, axis):
        k = f"k{axis}{axis}"
        if not np.min(np.asarray(getattr(b, k))) > 0:
            return False
        return not b.housing or float(getattr(grounded[b.housing], k)) > 0

    for axis in ("x", "y"):
        nodes = {b.node for b in bearings if holds(b, axis)}
        if len(nodes) < 2:
            raise ModelError(
                f"{where}.bearing: the rotor is not supported in {axis} (free-free rigid-body modes "
                f"are not analysed): needs k{axis}{axis} > 0 at two or more distinct nodes, "
                f"found {len(nodes)}"
            )


def load_model(source: str | Path) -> Rotor:
    """Load a rotor from a TOML file path or the name of an embedded example (`"acww1000"`).

    The file format is described in docs/model-format.md; SI units.

    Raises:
        ModelError: when the file is missing, is not TOML, or describes an invalid model.

    Example::

        >>> import rotorjax as rj
        >>> rotor = rj.load_model("acww1000")
        >>> rotor.n_nodes, rotor.disk_names(), rotor.bearing_names()
        (25, ['coupling', 'separator'], ['upper', 'lower'])
        >>> rj.load_model("no_such_rotor.toml")
        Traceback (most recent call last):
        ...
        rotorjax._errors.ModelError: model: no such file or embedded example: 'no_such_rotor.toml' (examples: acww1000)
    """
    from ..examples import EXAMPLES  # local import: examples depend on this module

    if isinstance(source, str) and source in EXAMPLES:
        path = EXAMPLES[source]
    else:
        path = Path(source)
        if not path.is_file():
            names = ", ".join(EXAMPLES)
            raise ModelError(f"model: no such file or embedded example: {str(source)!r} (examples: {names})")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path.name}: not a valid TOML file: {exc}") from None
    except UnicodeDecodeError:
        raise ModelError(f"{path.name}: not a valid TOML file: not UTF-8 text") from None
    return rotor_from_dict(data, source=path.name)
