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

from .._pytree import pytree_dataclass, static
from ._support_base import support_type, support_types
from ._supports import COEFFICIENTS

BEAM_THEORIES = ("rayleigh", "timoshenko")
#: the solver structures a model can have, most specific (fastest) first
STRUCTURES = ("isotropic", "hermitian", "general")
BEARING_FIELDS = COEFFICIENTS
#: the `Rotor` fields of the built-in support types, in the order of `Rotor.supports`
_STORED = ("bearings", "housings")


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
class Layer:
    """A concentric tube over a shaft section (a sleeve, a shrunk-on hub or impeller bore): a beam
    of its own over each of the section's elements, its matrices added to the section's, as ROSS
    assembles several shaft elements between the same two nodes (its "layered" elements).

    Arguments:
        od: outer diameter (m).
        id: inner diameter (m).
        material: key into `Rotor.materials` (static).
    """

    od: float
    id: float
    material: str = static()


@pytree_dataclass
class Section:
    """A shaft section split into `elements` equal beam elements: uniform, or tapered with
    diameters varying linearly from `od`, `id` at its start to `od_end`, `id_end` at its end
    (ROSS's conical shaft elements); a uniform section may carry concentric `layers`.

    Arguments:
        length: axial length (m).
        od: outer diameter (m) (at the start of a tapered section).
        id: inner diameter (m), 0 for a solid shaft.
        material: key into `Rotor.materials` (static).
        elements: number of equal elements (static).
        od_end, id_end: diameters at the section's end (m); None for a uniform section.
        layers: `Layer`s over the section (uniform sections only), each its own beam.
    """

    length: float
    od: float
    id: float
    material: str = static()
    elements: int = static(default=1)
    od_end: float | None = None
    id_end: float | None = None
    layers: tuple = ()

    @property
    def is_tapered(self) -> bool:
        return self.od_end is not None or self.id_end is not None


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
class Rotor:
    """A rotor: shaft sections in axial order from z = 0, disks and bearings on nodes.

    Support elements are kept by type: `bearings`, `housings`, and the elements of any other
    registered support type in `extra_supports` ({table key: tuple}); `supports_of(table)`
    reads a type's elements, `supports` all of them.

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
    housings: tuple = ()
    beam: str = static(default="rayleigh")
    structure: str = static(default="general")
    name: str = static(default="")
    extra_supports: dict = dataclasses.field(default_factory=dict)

    # ---- static mesh information -------------------------------------------------
    @property
    def n_elements(self) -> int:
        return sum(s.elements for s in self.sections)

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1

    @property
    def n_housings(self) -> int:
        return len(self.housings)

    @property
    def plane_size(self) -> int:
        """DOFs per bending plane: 2 per node (displacement, slope) and those of the support
        elements with DOFs of their own (1 per housing)."""
        return 2 * self.n_nodes + sum(len(s.own_dofs) // 2 for s in self.supports)

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the full model (4 per node, 2 per housing)."""
        return 2 * self.plane_size

    def housing_names(self):
        return [h.name or str(i) for i, h in enumerate(self.housings)]

    def housing_dofs(self, name) -> tuple:
        """Global (x, y) DOFs of the housing `name` (or index)."""
        return self.own_dofs_of("housing", name)

    def own_dofs_of(self, table: str, name) -> tuple:
        """Global DOFs of the own DOFs of support element `name` (or index) of type `table`
        (its x DOFs, then its y DOFs): after the shaft nodes' in each plane, in `supports` order."""
        group = self.supports_of(table)
        names = [s.name or str(i) for i, s in enumerate(group)]
        i = name if isinstance(name, int) else names.index(name)
        first = 2 * self.n_nodes
        for key, elements in self.support_groups().items():
            if key == table:
                first += sum(len(s.own_dofs) // 2 for s in elements[:i])
                break
            first += sum(len(s.own_dofs) // 2 for s in elements)
        p, n1 = len(group[i].own_dofs) // 2, self.plane_size
        return (*range(first, first + p), *range(n1 + first, n1 + first + p))

    def support_groups(self) -> dict:
        """{table key: its support elements}: bearings, housings, then the other registered
        types by table key (the order of `supports`)."""
        types = support_types()
        out = {k: tuple(getattr(self, f)) for f in _STORED for k, cls in types.items() if cls.rotor_field == f}
        out.update({k: tuple(self.extra_supports[k]) for k in sorted(self.extra_supports)})
        return out

    def supports_of(self, table: str) -> tuple:
        """The support elements of type `table` ("bearing", "housing", ...)."""
        cls = support_type(table)
        if cls is not None and cls.rotor_field:
            return tuple(getattr(self, cls.rotor_field))
        return tuple(self.extra_supports.get(table, ()))

    def with_supports(self, groups: dict) -> Rotor:
        """The rotor with the support elements of the types in `groups` ({table: elements})
        replaced (`structure` unchanged)."""
        fields, extra = {}, dict(self.extra_supports)
        for key, elements in groups.items():
            cls = support_type(key)
            if cls is not None and cls.rotor_field:
                fields[cls.rotor_field] = tuple(elements)
            elif elements or key in extra:
                extra[key] = tuple(elements)
        return dataclasses.replace(self, **fields, extra_supports=extra)

    @property
    def supports(self) -> tuple:
        """Every support element: bearings, then housings, then those of other types."""
        return tuple(s for elements in self.support_groups().values() for s in elements)

    @property
    def speed_dependent(self) -> bool:
        """True when a support element has coefficient tables over speed (static)."""
        return any(s.is_speed_dependent for s in self.supports)

    def at_speed(self, rpm) -> Rotor:
        """The rotor with every speed-dependent support element (bearing) replaced by its
        coefficients at the speed `rpm` (rpm, scalar; traced welcome); the rotor itself when
        nothing depends on speed."""
        if not self.speed_dependent:
            return self
        groups = self.support_groups()
        changed = {
            k: tuple(s.at_speed(rpm) for s in v) for k, v in groups.items() if any(s.is_speed_dependent for s in v)
        }
        return self.with_supports(changed)

    def split_speed_dependent(self) -> tuple:
        """(the rotor without its speed-dependent support elements, those elements): the solvers
        assemble the rest once and add the tabulated elements' blocks per speed. A speed-dependent
        element has no DOFs of its own (removing it keeps every DOF)."""
        tables = tuple(s for s in self.supports if s.is_speed_dependent)
        if not tables:
            return self, ()
        groups = self.support_groups()
        kept = {k: tuple(s for s in v if not s.is_speed_dependent) for k, v in groups.items()}
        return self.with_supports({k: v for k, v in kept.items() if len(v) != len(groups[k])}), tables

    def element_lengths(self):
        """Length of every element (m), shape (n_elements,)."""
        return jnp.concatenate([jnp.full((s.elements,), 1.0) * (s.length / s.elements) for s in self.sections])

    def node_positions(self):
        """Axial position of every node (m), shape (n_nodes,)."""
        return jnp.concatenate([jnp.zeros(1), jnp.cumsum(self.element_lengths())])

    def element_properties(self):
        """Per-element arrays: length, od, id (at the element's start), od_end, id_end (at its
        end), E, rho, nu (each shape (n_elements,)). A tapered section's diameters vary
        linearly along it, so its elements are conical."""

        def per_element(value, section):
            return jnp.full((section.elements,), 1.0) * value

        def along(start, end, section, offset):
            if end is None:
                return per_element(start, section)
            t = (jnp.arange(section.elements) + offset) / section.elements
            return start + (end - start) * t

        secs = self.sections
        mats = [self.materials[s.material] for s in secs]
        cat = jnp.concatenate
        return dict(
            length=self.element_lengths(),
            od=cat([along(s.od, s.od_end, s, 0.0) for s in secs]),
            id=cat([along(s.id, s.id_end, s, 0.0) for s in secs]),
            od_end=cat([along(s.od, s.od_end, s, 1.0) for s in secs]),
            id_end=cat([along(s.id, s.id_end, s, 1.0) for s in secs]),
            E=cat([per_element(m.E, s) for m, s in zip(mats, secs)]),
            rho=cat([per_element(m.rho, s) for m, s in zip(mats, secs)]),
            nu=cat([per_element(m.nu, s) for m, s in zip(mats, secs)]),
        )

    @property
    def is_tapered(self) -> bool:
        return any(s.is_tapered for s in self.sections)

    @property
    def is_layered(self) -> bool:
        return any(s.layers for s in self.sections)

    def layer_properties(self):
        """Per layer and element it covers (`Layer`): element index (numpy int, static) and the
        keys of `element_properties` (od_end, id_end: a layer is uniform), each shape
        (n_layer_elements,)."""
        import numpy as np

        index, rows = [], []
        first = 0
        for s in self.sections:
            for layer in s.layers:
                m = self.materials[layer.material]
                index.append(np.arange(first, first + s.elements))
                rows.append((s.length / s.elements, layer.od, layer.id, m.E, m.rho, m.nu, s.elements))
            first += s.elements
        out = {"element": np.concatenate(index) if index else np.zeros(0, dtype=int)}
        for k, name in enumerate(("length", "od", "id", "E", "rho", "nu")):
            out[name] = jnp.concatenate([jnp.full((r[6],), 1.0) * r[k] for r in rows]) if rows else jnp.zeros(0)
        out["od_end"], out["id_end"] = out["od"], out["id"]
        return out

    def disk_names(self):
        return [d.name or str(i) for i, d in enumerate(self.disks)]

    def bearing_names(self):
        return [b.name or str(i) for i, b in enumerate(self.bearings)]

    def replace(self, **changes) -> Rotor:
        return dataclasses.replace(self, **changes)


def support_structure(*groups) -> str:
    """The most specific solver structure the (concrete) values of the support elements in
    `groups` (sequences of them) allow."""
    supports = tuple(s for g in groups for s in g)
    if all(s.is_isotropic for s in supports):
        return "isotropic"
    if all(s.is_symmetric for s in supports):
        return "hermitian"
    return "general"
