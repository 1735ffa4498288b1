"""Build a validated `Rotor` from a dict (the TOML model format) or a model file."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from .._errors import ModelError
from .._validate import check_keys, node_on_shaft, number
from ._rotor import (
    BEAM_THEORIES,
    BEARING_FIELDS,
    Bearing,
    Disk,
    Material,
    Rotor,
    Section,
    support_structure,
)

_TOP_KEYS = ("name", "beam", "material", "shaft", "disk", "bearing")
_MATERIAL_KEYS = ("E", "rho", "nu", "G")
_SHAFT_KEYS = ("length", "od", "id", "material", "elements")
_DISK_KEYS = ("name", "at", "mass", "Id", "Ip")
_BEARING_KEYS = ("name", "at", *BEARING_FIELDS)


def _check_keys(table, allowed, where):
    check_keys(table, allowed, where, ModelError)


def _number(table, key, where, **kw):
    return number(table, key, where, ModelError, **kw)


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


def rotor_from_dict(data: dict, *, source: str = "model") -> Rotor:
    """Build and validate a rotor from the TOML model format as a dict.

    Arguments:
        data: the parsed model (see the README for the format; SI units).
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
        length = _number(table, "length", where, positive=True)
        od = _number(table, "od", where, positive=True)
        idia = _number(table, "id", where, required=False, default=0.0, nonnegative=True)
        if idia >= od:
            raise ModelError(f"{where}.id: inner diameter {idia} must be smaller than od {od}")
        mat = table.get("material")
        if mat is None:
            if len(materials) == 1:
                mat = next(iter(materials))
            else:
                raise ModelError(f"{where}.material: missing required key (several materials defined)")
        if mat not in materials:
            raise ModelError(f"{where}.material: unknown material {mat!r}; defined: {', '.join(materials)}")
        n = table.get("elements", 1)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ModelError(f"{where}.elements: must be an integer >= 1, got {n!r}")
        sections.append(Section(length=length, od=od, id=idia, material=mat, elements=n))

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
        disks.append(
            Disk(
                mass=_number(table, "mass", where, positive=True),
                Id=_number(table, "Id", where, nonnegative=True),
                Ip=_number(table, "Ip", where, nonnegative=True),
                node=node,
                name=dname,
            )
        )

    bearings, seen = [], set()
    bearings_in = data.get("bearing", [])
    if not isinstance(bearings_in, list):
        raise ModelError(f"{w}.bearing: expected an array of tables [[bearing]], got {bearings_in!r}")
    for i, table in enumerate(bearings_in):
        where = f"{w}.bearing[{i}]"
        _check_keys(table, _BEARING_KEYS, where)
        bname = _name(table, where, seen, "bearing")
        node = _node_at(table, where, positions)
        vals = {}
        for f in BEARING_FIELDS:
            vals[f] = _number(
                table, f, where, required=False, default=0.0, nonnegative=f in ("kxx", "kyy", "cxx", "cyy")
            )
        bearings.append(Bearing(**vals, node=node, name=bname))

    _check_supported(bearings, positions, w)
    return Rotor(
        materials=materials,
        sections=tuple(sections),
        disks=tuple(disks),
        bearings=tuple(bearings),
        beam=beam,
        structure=support_structure(bearings),
        name=name,
    )


def _check_supported(bearings, positions, where):
    """Lateral stiffness must hold the rotor in both planes: two supports at distinct nodes."""
    for axis in ("x", "y"):
        nodes = {b.node for b in bearings if getattr(b, f"k{axis}{axis}") > 0}
        if len(nodes) < 2:
            raise ModelError(
                f"{where}.bearing: the rotor is not supported in {axis} (free-free rigid-body modes "
                f"are not analysed): needs k{axis}{axis} > 0 at two or more distinct nodes, "
                f"found {len(nodes)}"
            )


def load_model(source: str | Path) -> Rotor:
    """Load a rotor from a TOML file path or the name of an embedded example (`"acww1000"`).

    The file format is described in the README ("Model file format"); SI units.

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
