"""Read a rotor saved by ROSS 3.x (`Rotor.save`, a TOML file) into rotorjax's model format.

ROSS writes one table per element, keyed "<Class>_<tag>" (ShaftElement, DiskElement,
BearingElement, ...), shaft elements numbered by their left node `n`, with the material as a
sub-table. rotorjax keeps the lateral DOFs (ROSS's axial and torsional ones are decoupled
from them in a linear model). What maps:

* ShaftElement: one beam element per ROSS element (a section with `elements = 1`; a conical
  one, odl != odr or idl != idr, a tapered section with od_end, id_end),
  Rayleigh (`shear_effects = false`) or Timoshenko with Cowper's coefficient
  (`shear_effects = true`, `shear_method_calc = "cowper"`), rotary inertia and gyroscopic
  terms on; the material from E, rho and G_s; layered elements (several between the same two
  nodes, as ROSS's compressor_example has: a shaft with sleeves and impeller bores over it, which
  ROSS assembles by summing) become one section with concentric `layers` (the innermost element
  is the section; all must have the same length);
* DiskElement: mass, Id, Ip at node n;
* BearingElement / SealElement: a bearing with kxx ... cyx, constant or tabulated against
  speed (ROSS's `speed`, rad/s, becomes the table's `rpm`; same interpolation; outside the
  table `extrapolation = "linear"` from the end slopes, as ROSS 3.x extrapolates, where
  rotorjax's own default holds the end values: a `UserWarning` says so once per conversion); ROSS's
  mxx ... added masses must be zero; kzz and czz act on the axial DOF and are dropped;
* a housing: a bearing linked (`n_link = L`) to a node L off the shaft that carries one
  PointMass (its mx, my) and one support to the ground (its constant kxx ... cyx) becomes a
  rotorjax `[[housing]]` (named after the point mass) with `housing = name` on the bearing.

Anything else is one `ModelError` naming the element and what cannot be represented: frequency
tables, bearings linked to a shaft node (coaxial rotors) or in chains of links, bearing mass
coefficients, point masses on the shaft or linked to no bearing, magnetic bearings, tapered layered
elements, axial force or torque, proportional damping, elements without rotary
inertia or gyroscopic terms, mixed beam theories.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

from ._errors import ModelError
from .model import BEARING_FIELDS, Rotor, rotor_from_dict, support_types

#: bearing coefficients rotorjax keeps (lateral)
_LATERAL = BEARING_FIELDS
#: ROSS bearing coefficients that must be zero (added masses)
_MASSES = ("mxx", "myy", "mxy", "myx")
#: keys of a ROSS bearing table that carry no physics rotorjax needs
_BEARING_IGNORED = ("tag", "color", "scale_factor", "interpolation", "kzz", "czz", "mzz", "n", "n_link")
#: element classes and how they are read
_SUPPORT_CLASSES = ("BearingElement", "SealElement")


def _fail(where: str, what: str):
    raise ModelError(f"{where}: {what}")


def _scalar(table, key, where):
    v = table.get(key, 0.0)
    if isinstance(v, list):
        if len(v) != 1:
            _fail(where, f"{key} is a table of {len(v)} values (speed/frequency-dependent): not representable")
        v = v[0]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        _fail(where, f"{key}: expected a finite number, got {v!r}")
    return float(v)


def ross_model_dict(data: dict, *, source: str = "ROSS model") -> dict:
    """rotorjax's model dict (the TOML format of `rotorjax.rotor_from_dict`) from a parsed
    ROSS `Rotor.save` file; raises ModelError naming the first element it cannot represent."""
    version = _version(data, source)
    legacy = not version.startswith("3.")
    if legacy:
        data = _speed_tables_of_ross2(data)
    params = data.get("parameters", {})
    for key in ("default_damping_ratio", "alpha", "beta"):
        if float(params.get(key, 0.0) or 0.0) != 0.0:
            _fail(f"{source}.parameters.{key}", f"proportional damping is not representable, got {params[key]!r}")

    shafts, disks, supports, masses = [], [], [], []
    for key, table in data.items():
        if key in ("ross_version", "parameters", "_note") or not isinstance(table, dict):
            continue
        cls = key.split("_", 1)[0]
        where = f"{source}: element {key!r}"
        if cls == "ShaftElement":
            shafts.append((key, table))
        elif cls == "DiskElement":
            disks.append((key, table))
        elif cls in _SUPPORT_CLASSES:
            supports.append((key, _ross_defaults(table)))
        elif cls == "PointMass":
            masses.append((key, table))
        else:
            _fail(
                where,
                f"{cls} is not representable in rotorjax (shaft, disk, bearing and seal elements are)",
            )

    if not shafts:
        _fail(source, "no ShaftElement tables")
    shafts.sort(key=lambda kt: (int(kt[1]["n"]), float(kt[1].get("idl", 0.0))))
    by_node = {}
    for key, t in shafts:
        by_node.setdefault(int(t["n"]), []).append((key, t))
    ns = list(by_node)
    if ns != list(range(len(ns))):
        _fail(source, f"shaft elements must run over nodes 0, 1, 2, ... without gaps, got nodes {ns}")

    materials, sections, theories = {}, [], set()

    def material(key, t):
        where = f"{source}: element {key!r}"
        m = t.get("material")
        if not isinstance(m, dict):
            _fail(where, "no material table")
        name = str(m.get("name", "material")).replace(".", "_") or "material"
        mat = {"E": float(m["E"]), "rho": float(m["rho"]), "G": float(m["G_s"])}
        if name in materials and materials[name] != mat:
            _fail(where, f"material {name!r} differs from another element's material of the same name")
        materials[name] = mat
        return name

    for n in ns:
        group = by_node[n]
        for key, t in group:
            where = f"{source}: element {key!r}"
            for flag in ("rotary_inertia", "gyroscopic"):
                if not t.get(flag, True):
                    _fail(where, f"{flag} = false is not representable (rotorjax always includes it)")
            shear = bool(t.get("shear_effects", True))
            if shear and t.get("shear_method_calc", "cowper") != "cowper":
                _fail(
                    where,
                    f"shear_method_calc {t.get('shear_method_calc')!r}: only Cowper's coefficient is representable",
                )
            theories.add("timoshenko" if shear else "rayleigh")
            for k in ("axial_force", "torque", "alpha", "beta"):
                if float(t.get(k, 0.0) or 0.0) != 0.0:
                    _fail(where, f"{k} = {t[k]!r} is not representable")
            if len(group) > 1 and (t["odl"] != t["odr"] or t["idl"] != t["idr"]):
                dims = f"odl {t['odl']}, odr {t['odr']}, idl {t['idl']}, idr {t['idr']}"
                _fail(where, f"tapered layered element ({dims}) is not representable")
        (key0, t0), rest = group[0], group[1:]
        for key, t in rest:
            # layered elements (several between the same nodes, ROSS sums them): the innermost
            # is the section, the others its concentric layers
            if float(t["L"]) != float(t0["L"]):
                _fail(
                    f"{source}: element {key!r}",
                    f"layered with {key0!r} at node {n} but of another length ({t['L']} m, not {t0['L']} m)",
                )
        section = {"length": float(t0["L"]), "od": float(t0["odl"]), "id": float(t0["idl"])}
        if t0["odl"] != t0["odr"] or t0["idl"] != t0["idr"]:  # a conical element: a tapered section
            section.update(od_end=float(t0["odr"]), id_end=float(t0["idr"]))
        section.update(material=material(key0, t0), elements=1)
        if rest:
            section["layers"] = [
                {"od": float(t["odl"]), "id": float(t["idl"]), "material": material(key, t)} for key, t in rest
            ]
        sections.append(section)
    if len(theories) > 1:
        _fail(source, "shaft elements mix shear_effects true and false: one beam theory per rotor is representable")

    positions = [0.0]
    for s in sections:
        positions.append(positions[-1] + s["length"])

    def at(node, where):
        node = int(node)
        if not 0 <= node < len(positions):
            _fail(where, f"node {node} is not on the shaft (nodes 0 to {len(positions) - 1})")
        return positions[node]

    disk_tables = []
    for key, t in disks:
        where = f"{source}: element {key!r}"
        disk_tables.append(
            {
                "name": _clean_name(t.get("tag", key)),
                "at": at(t["n"], where),
                "mass": _scalar(t, "m", where),
                "Id": _scalar(t, "Id", where),
                "Ip": _scalar(t, "Ip", where),
            }
        )
    housings, housing_of = _housings(supports, masses, len(positions), source)
    bearing_tables = []
    for key, t in supports:
        where = f"{source}: element {key!r}"
        if int(t["n"]) >= len(positions):
            continue  # a housing's springs to the ground (`_housings`)
        if t.get("frequency") is not None:
            _fail(where, "coefficients tabulated against frequency: not representable")
        speed = t.get("speed")
        if speed is not None and len(speed) > 1:
            # a speed table (rad/s in ROSS): rotorjax's bearing table over rpm, same interpolation,
            # and ROSS's linear extrapolation from the end slopes outside it
            for k in _MASSES:
                if any(float(v) != 0.0 for v in t.get(k, [0.0])):
                    _fail(where, f"bearing mass coefficient {k} is not representable")
            unknown = [k for k in t if k not in (*_LATERAL, *_MASSES, *_BEARING_IGNORED, "speed")]
            if unknown:
                _fail(where, f"unknown key(s) {', '.join(unknown)}: not representable")
            entry = {"name": _clean_name(t.get("tag", key)), "at": at(t["n"], where)}
            entry["rpm"] = [float(v) * 30.0 / math.pi for v in speed]
            entry["interpolation"] = str(t.get("interpolation", "pchip"))
            entry["extrapolation"] = "linear"
            for k in _LATERAL:
                v = t.get(k, [0.0] * len(speed))
                v = v if isinstance(v, list) else [v]
                if len(v) == 1:
                    entry[k] = float(v[0])
                elif len(v) == len(speed):
                    entry[k] = [float(x) for x in v]
                else:
                    _fail(where, f"{k} has {len(v)} values for {len(speed)} table speeds")
            bearing_tables.append(entry)
            continue
        for k in _MASSES:
            if _scalar(t, k, where) != 0.0:
                _fail(where, f"bearing mass coefficient {k} = {_scalar(t, k, where)} is not representable")
        unknown = [k for k in t if k not in (*_LATERAL, *_MASSES, *_BEARING_IGNORED, "speed")]
        if unknown:
            _fail(where, f"unknown key(s) {', '.join(unknown)}: not representable")
        entry = {"name": _clean_name(t.get("tag", key)), "at": at(t["n"], where)}
        entry.update({k: _scalar(t, k, where) for k in _LATERAL})
        if key in housing_of:
            entry["housing"] = housing_of[key]
        bearing_tables.append(entry)

    _unique(disk_tables, "disk")
    _unique(bearing_tables, "bearing")
    tabulated = sum(1 for t in bearing_tables if "rpm" in t)
    if tabulated:
        how = (
            "ROSS 2.x interpolated them with a cubic smoothing spline (scipy's UnivariateSpline): between "
            "the table speeds the values differ, at them they agree"
            if legacy
            else "as ROSS 3.x does"
        )
        warnings.warn(
            f'{source}: {tabulated} bearing/seal table(s) over speed converted with extrapolation = "linear" '
            f"(the end slopes continued outside the table speeds; {how}); rotorjax's own default holds the "
            "end values",
            stacklevel=3,
        )
    out = {
        "name": f"{source} (from ROSS {version})",
        "beam": theories.pop(),
        "material": materials,
        "shaft": sections,
        "disk": disk_tables,
        "bearing": bearing_tables,
    }
    if housings:
        out["housing"] = housings
    return out


def _ross_defaults(t: dict) -> dict:
    """ROSS's BearingElement defaults for keys a saved file may leave out: kyy = kxx, cyy = cxx
    (its `None` defaults, which a TOML file cannot hold)."""
    t = dict(t)
    for y, x in (("kyy", "kxx"), ("cyy", "cxx"), ("myy", "mxx")):
        if y not in t and x in t:
            t[y] = t[x]
    return t


def _version(data, source: str) -> str:
    """The ROSS version that wrote the file: its `ross_version` (2.x or 3.x), or "2.x" for a
    file of element tables without one (ROSS 2.0-2.2's `Rotor.save` wrote no version)."""
    if not isinstance(data, dict):
        _fail(source, "not a ROSS rotor file (save it with ROSS's Rotor.save)")
    if "ross_version" not in data:
        elements = [k for k, v in data.items() if isinstance(v, dict) and k.split("_", 1)[0].endswith("Element")]
        if "parameters" in data and elements:
            return "2.x"
        _fail(source, "not a ROSS rotor file (no 'ross_version' and no element tables; save it with ROSS's Rotor.save)")
    version = str(data["ross_version"])
    if not (version.startswith("3.") or version.startswith("2.")):
        _fail(f"{source}.ross_version", f"files from ROSS 2.x and 3.x are read, got {version!r}")
    return version


def _speed_tables_of_ross2(data: dict) -> dict:
    """ROSS 2.x's bearing and seal tables keyed `frequency` (the rotor speed, rad/s, in ROSS 2.x;
    in 3.x `frequency` is the whirl frequency and `speed` the rotor speed) as 3.x `speed` tables."""
    out = {}
    for key, t in data.items():
        if isinstance(t, dict) and key.split("_", 1)[0] in _SUPPORT_CLASSES and "frequency" in t and "speed" not in t:
            t = {("speed" if k == "frequency" else k): v for k, v in t.items()}
        out[key] = t
    return out


def _housings(supports, masses, n_shaft_nodes: int, source: str) -> tuple[list, dict]:
    """Bearing housings from ROSS's linked supports: a bearing at a shaft node with `n_link = L`
    (L off the shaft), the point mass at L and the one support at L to the ground become a
    rotorjax housing (mass mx, my; that support's coefficients) the bearing connects to.
    Returns (housing tables, {bearing key: housing name}); raises ModelError for what is not
    representable (a link to a shaft node: coaxial rotors; a chain of links; no mass or no
    ground support at L; a point mass on the shaft)."""
    on_shaft = lambda t: 0 <= int(t["n"]) < n_shaft_nodes
    by_node_mass = {}
    for key, t in masses:
        where = f"{source}: element {key!r}"
        if on_shaft(t):
            _fail(where, f"a point mass on shaft node {int(t['n'])} is not representable (use a disk)")
        by_node_mass.setdefault(int(t["n"]), []).append((key, t))
    ground = {}
    for key, t in supports:
        if not on_shaft(t):
            ground.setdefault(int(t["n"]), []).append((key, t))
    tables, housing_of, made = [], {}, {}
    for key, t in supports:
        where = f"{source}: element {key!r}"
        link = t.get("n_link")
        if link is None:
            continue
        link = int(link)
        if not on_shaft(t):
            _fail(
                where, f"linked from node {int(t['n'])} to node {link}: chains of linked supports are not representable"
            )
        if 0 <= link < n_shaft_nodes:
            _fail(where, f"linked to shaft node {link} (coaxial rotors): not representable")
        if link not in made:
            pm = by_node_mass.get(link, [])
            springs = [(k, g) for k, g in ground.get(link, []) if g.get("n_link") is None]
            if len(pm) != 1:
                _fail(where, f"linked to node {link}, which has {len(pm)} point masses (a housing needs one)")
            if len(springs) != 1:
                _fail(
                    where,
                    f"linked to node {link}, which has {len(springs)} supports to the ground (a housing needs one)",
                )
            (pkey, p), (skey, g) = pm[0], springs[0]
            gwhere = f"{source}: element {skey!r}"
            if (g.get("speed") is not None and len(g["speed"]) > 1) or g.get("frequency") is not None:
                _fail(gwhere, "a housing's springs with coefficients tabulated over speed: not representable")
            for k in _MASSES:
                if _scalar(g, k, gwhere) != 0.0:
                    _fail(gwhere, f"bearing mass coefficient {k} = {_scalar(g, k, gwhere)} is not representable")
            name = _clean_name(p.get("tag", pkey))
            mx = float(p.get("mx", p.get("m", 0.0)) or 0.0)
            my = float(p.get("my", p.get("m", 0.0)) or 0.0)
            housing = {"name": name, "mx": mx, "my": my}
            housing.update({k: _scalar(g, k, gwhere) for k in _LATERAL})
            tables.append(housing)
            made[link] = name
        housing_of[key] = made[link]
    for node, items in by_node_mass.items():
        if node not in made:
            _fail(
                f"{source}: element {items[0][0]!r}",
                f"a point mass at node {node} that no bearing links to: not representable",
            )
    for node, items in ground.items():
        if node not in made:
            _fail(
                f"{source}: element {items[0][0]!r}",
                f"a support at node {node}, off the shaft, that no bearing links to",
            )
    _unique(tables, "housing")
    return tables, housing_of


def _clean_name(tag) -> str:
    name = str(tag).strip().replace(".", "_").replace(" ", "_")
    return f"e{name}" if name.isdigit() else name


def _unique(tables, kind):
    seen = {}
    for t in tables:
        n = t["name"]
        seen[n] = seen.get(n, 0) + 1
        if seen[n] > 1:
            t["name"] = f"{n}_{seen[n]}"


def _read(path) -> tuple[dict, str]:
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"model: no such file: {str(path)!r}")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8")), p.name
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p.name}: not a valid TOML file: {exc}") from None
    except UnicodeDecodeError:
        raise ModelError(f"{p.name}: not a valid TOML file: not UTF-8 text") from None


def from_ross(path: str | Path) -> Rotor:
    """A `Rotor` from a ROSS 3.x `Rotor.save` TOML file (lateral DOFs; see the module docstring
    for what maps). Raises ModelError naming the first element that cannot be represented."""
    data, name = _read(path)
    return rotor_from_dict(ross_model_dict(data, source=name), source=name)


def _toml_value(v) -> str:
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def model_toml(model: dict) -> str:
    """rotorjax's TOML model text of a model dict (floats written with all their digits)."""
    lines = [f"name = {_toml_value(model['name'])}", f"beam = {_toml_value(model['beam'])}", ""]
    for key, mat in model["material"].items():
        lines.append(f"[material.{key}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in mat.items()]
        lines.append("")
    for group in ("shaft", "disk", *support_types()):
        for t in model.get(group, ()):
            lines.append(f"[[{group}]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in t.items()]
            lines.append("")
    return "\n".join(lines)


def convert(path, out_path, *, force: bool = False) -> dict:
    """Write the rotorjax model of ROSS file `path` to `out_path` (TOML); refuses to overwrite
    an existing file unless `force`. Returns the model dict (validated by building it)."""
    data, name = _read(path)
    model = ross_model_dict(data, source=name)
    rotor_from_dict(model, source=name)  # validate before writing anything
    out = Path(out_path)
    if out.exists() and not force:
        raise ModelError(f"output: {out_path} exists; pass --force to overwrite it")
    if not out.parent.exists():
        raise ModelError(f"output: directory {out.parent} does not exist")
    header = f"# converted from {name} by rotorjax convert (lateral DOFs of the ROSS model)\n"
    out.write_text(header + model_toml(model), encoding="utf-8")
    return model


__all__ = ["convert", "from_ross", "model_toml", "ross_model_dict"]
