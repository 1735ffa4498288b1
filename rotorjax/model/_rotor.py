"""The rotor model: immutable pytrees of materials, shaft sections, rigid disks and bearings.

Conventions (fixed once for the whole library):

* the shaft axis is `z`, from axial position 0 at the first node; lateral axes `x`, `y`;
* spin is `+Omega` about `+z`; forward whirl is an orbit turning in the direction of spin;
* per node four degrees of freedom: displacements `ux`, `uy` and rotations `rx`, `ry` about
  `x` and `y` (right-handed, small angles, so `ry = d ux / dz` and `rx = -d uy / dz`);
* all values in SI units (m, kg, N/m, N s/m, Pa); speeds in rad/s inside the library.

Every numeric value is a differentiable leaf; names, counts, node indices, the beam theory and
the support `structure` are static metadata.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from .._pytree import pytree_dataclass, static

BEAM_THEORIES = ("rayleigh", "timoshenko")
#: the solver structures a model can have, most specific (fastest) first
STRUCTURES = ("isotropic", "hermitian", "general")
BEARING_FIELDS = ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx")


@pytree_dataclass
class Material:
    """An isotropic elastic material.

    Arguments:
        E: Young's modulus (Pa).
        rho: density (kg/m^3).
        nu: Poisson's ratio (the shear modulus is `E / (2 (1 + nu))`).
    """

    E: float
    rho: float
    nu: float

    @property
    def G(self):
        """Shear modulus (Pa)."""
        return self.E / (2.0 * (1.0 + self.nu))


@pytree_dataclass
class Section:
    """A uniform shaft section split into `elements` equal beam elements.

    Arguments:
        length: axial length (m).
        od: outer diameter (m).
        id: inner diameter (m), 0 for a solid shaft.
        material: key into `Rotor.materials` (static).
        elements: number of equal elements (static).
    """

    length: float
    od: float
    id: float
    material: str = static()
    elements: int = static(default=1)


@pytree_dataclass
class Disk:
    """A rigid disk at a node.

    Arguments:
        mass: mass (kg).
        Id: diametral moment of inertia about a diameter through the mass centre (kg m^2).
        Ip: polar moment of inertia (kg m^2); independent of `Id`.
        node: node index (static).
        name: optional name (static).
    """

    mass: float
    Id: float
    Ip: float
    node: int = static()
    name: str = static(default="")


@pytree_dataclass
class Bearing:
    """A linear bearing (spring and damper to ground) at a node.

    Stiffness `k..` in N/m, damping `c..` in N s/m; `kxy` is the force in x per unit y.
    """

    kxx: float
    kyy: float
    kxy: float
    kyx: float
    cxx: float
    cyy: float
    cxy: float
    cyx: float
    node: int = static()
    name: str = static(default="")


@pytree_dataclass
class Rotor:
    """A rotor: shaft sections in axial order from z = 0, disks and bearings on nodes.

    `structure` (static) says which eigen-solver path the supports allow:
    `"isotropic"` (kxx = kyy, no cross-coupling, no damping: real symmetric whirl problem),
    `"hermitian"` (no damping, symmetric stiffness: Hermitian pencil) or `"general"`.
    Build rotors with `rotorjax.rotor_from_dict` / `rotorjax.load_model`, which validate
    the input and derive `structure` from the values.
    """

    materials: dict
    sections: tuple
    disks: tuple
    bearings: tuple
    beam: str = static(default="rayleigh")
    structure: str = static(default="general")
    name: str = static(default="")

    # ---- static mesh information -------------------------------------------------
    @property
    def n_elements(self) -> int:
        return sum(s.elements for s in self.sections)

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the full model (4 per node)."""
        return 4 * self.n_nodes

    def element_lengths(self):
        """Length of every element (m), shape (n_elements,)."""
        return jnp.concatenate([jnp.full((s.elements,), 1.0) * (s.length / s.elements) for s in self.sections])

    def node_positions(self):
        """Axial position of every node (m), shape (n_nodes,)."""
        return jnp.concatenate([jnp.zeros(1), jnp.cumsum(self.element_lengths())])

    def element_properties(self):
        """Per-element arrays: length, od, id, E, rho, nu (each shape (n_elements,))."""

        def per_element(value, section):
            return jnp.full((section.elements,), 1.0) * value

        secs = self.sections
        mats = [self.materials[s.material] for s in secs]
        cat = jnp.concatenate
        return dict(
            length=self.element_lengths(),
            od=cat([per_element(s.od, s) for s in secs]),
            id=cat([per_element(s.id, s) for s in secs]),
            E=cat([per_element(m.E, s) for m, s in zip(mats, secs)]),
            rho=cat([per_element(m.rho, s) for m, s in zip(mats, secs)]),
            nu=cat([per_element(m.nu, s) for m, s in zip(mats, secs)]),
        )

    def disk_names(self):
        return [d.name or str(i) for i, d in enumerate(self.disks)]

    def bearing_names(self):
        return [b.name or str(i) for i, b in enumerate(self.bearings)]

    def replace(self, **changes) -> Rotor:
        return dataclasses.replace(self, **changes)


def support_structure(bearings) -> str:
    """The most specific solver structure the (concrete) bearing values allow."""
    iso = True
    herm = True
    for b in bearings:
        v = {f: float(np.asarray(getattr(b, f))) for f in BEARING_FIELDS}
        damped = any(v[f] != 0.0 for f in ("cxx", "cyy", "cxy", "cyx"))
        if damped or v["kxy"] != v["kyx"]:
            herm = False
        if damped or v["kxx"] != v["kyy"] or v["kxy"] != 0.0 or v["kyx"] != 0.0:
            iso = False
    if iso:
        return "isotropic"
    if herm:
        return "hermitian"
    return "general"
