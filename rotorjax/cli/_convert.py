"""`rotorjax convert`: a rotor saved by ROSS 3.x or 2.x (`Rotor.save`, TOML) to a rotorjax model file."""

from __future__ import annotations

from ..model import rotor_from_dict
from ..ross_import import convert
from ._io import add_force, out


def register(sub):
    p = sub.add_parser("convert", help="convert a ROSS 3.x or 2.x model file (Rotor.save TOML) to a rotorjax model")
    p.add_argument("ross_model", metavar="ROSS_MODEL.toml", help="file written by ROSS's Rotor.save")
    p.add_argument("output", metavar="OUT.toml", help="rotorjax model file to write")
    add_force(p)
    p.set_defaults(func=run_convert)


def run_convert(args):
    model = convert(args.ross_model, args.output, force=args.force)
    rotor = rotor_from_dict(model, source=args.output)
    out(
        f"wrote {args.output}: {len(model['shaft'])} shaft elements ({model['beam']}), {len(model['disk'])} disks, "
        f"{len(model['bearing'])} bearings, {rotor.n_dof} lateral DOFs"
    )
    return 0
