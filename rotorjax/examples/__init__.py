"""Embedded example models (TOML files shipped with the package)."""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).parent

#: example name -> model file
EXAMPLES = {p.stem: p for p in sorted(_HERE.glob("*.toml"))}


def acww1000():
    """The ACWW 1000 sugar-centrifuge rotor (coupling and separator of the paper's Table 1).

    See `rotorjax/examples/acww1000.toml` for every assumption the paper does not settle.
    """
    from ..model import load_model

    return load_model("acww1000")


__all__ = ["EXAMPLES", "acww1000"]
