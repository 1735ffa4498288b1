"""Embedded example models (TOML files shipped with the package)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..model import Rotor

from .._float64 import float64

_HERE = Path(__file__).parent

#: example name -> model file
EXAMPLES = {p.stem: p for p in sorted(_HERE.glob("*.toml"))}


@float64
def acww1000() -> Rotor:
    """The ACWW 1000 sugar-centrifuge rotor of Zachwieja,
    "Numerical analysis of vertical rotor dynamics of ACWW 1000 centrifuge":
    a uniform 70 mm shaft 1.2 m long, the coupling and the hung separator of the paper's Table 1
    ("substitute model"), two isotropic bearings.

    See `rotorjax/examples/acww1000.toml` for every assumption the paper does not settle, and
    docs/paper-reproduction.md for how the model compares with the paper.

    Example::

        >>> import rotorjax as rj
        >>> rotor = rj.examples.acww1000()
        >>> rotor.name, rotor.n_elements, rotor.n_dof, rotor.structure
        ('ACWW 1000 centrifuge rotor', 24, 100, 'isotropic')
    """
    from ..model import load_model

    return load_model("acww1000")


__all__ = ["EXAMPLES", "acww1000"]
