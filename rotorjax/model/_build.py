"""Build a validated `Rotor` from a dict (the TOML model format) or a model file."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from .._errors import ModelError
from .._validate import check_keys
from ._fields import DISK_FIELDS, SECTION_FIELDS
from ._rotor import BEAM_THEORIES, Disk, Layer, Material, Rotor, Section, support_structure
from ._support_base import Reader, support_types
from ._supports import Bearing, Housing  # noqa: F401  (registers the built-in support types)

_BASE_KEYS = ("name", "beam", "material", "shaft", "disk")
_MATERIAL_KEYS = ("E", "rho", "nu", "G")
_SHAFT_KEYS = ("length", "od", "id", "od_end", "id_end", "material", "elements", "layers")
_LAYER_KEYS = ("od", "id", "material")
_DISK_KEYS = ("name", "at", "mass", "Id", "Ip")


def _check_keys(table, allowed, where):
    check_keys(table, allowed, where, ModelError)


_PLAIN = Reader(positions=np.zeros(0))  # the field and number checks (no node positions)


def _number(table, key, where, **kw):
    return _PLAIN.number(table, key, where, **kw)


def _field(table, f, where, *, required=True, default=None):
    """`table[f.name]` as a number checked against the `Field` f (the one range table)."""
    return _PLAIN.field(table, f, where, required=required, default=default)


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
    _check_keys(data, (*_BASE_KEYS, *support_types()), w)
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

    reader = Reader(positions=positions)
    disks, seen = [], set()
    disks_in = data.get("disk", [])
    if not isinstance(disks_in, list):
        raise ModelError(f"{w}.disk: expected an array of tables [[disk]], got {disks_in!r}")
    for i, table in enumerate(disks_in):
        where = f"{w}.disk[{i}]"
        _check_keys(table, _DISK_KEYS, where)
        dname = reader.name(table, where, seen, "disk")
        node = reader.node(table, where)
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

    # support elements, type by type in registry order (housings before the bearings that use them)
    for key, cls in support_types().items():
        given = data.get(key, [])
        if not isinstance(given, list):
            raise ModelError(f"{w}.{key}: expected an array of tables [[{key}]], got {given!r}")
        seen = set()
        reader.built[key] = [cls.from_table(table, f"{w}.{key}[{i}]", reader, seen) for i, table in enumerate(given)]
    for key, cls in support_types().items():
        cls.check_model(reader.built[key], reader.built, w)
    supports = [s for elements in reader.built.values() for s in elements]
    _check_supported(supports, reader.built, w)
    rotor = Rotor(
        materials=materials,
        sections=tuple(sections),
        disks=tuple(disks),
        bearings=(),
        beam=beam,
        name=name,
    ).with_supports({k: tuple(v) for k, v in reader.built.items()})
    return rotor.replace(structure=support_structure(rotor.supports))


def _check_supported(supports, built, where):
    """Lateral stiffness must hold the rotor in both planes: two supports at distinct nodes, with
    stiffness > 0 at every table speed (through a housing: the housing's stiffness too)."""
    for axis in ("x", "y"):
        nodes = {n for s in supports for n in s.supported_nodes(axis, built)}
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
