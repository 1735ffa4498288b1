"""Global matrices of a rotor, assembled without Python loops over elements.

Global DOF ordering (block by bending plane), n1 = 2 * n_nodes:

    q = [ux_0, ry_0, ux_1, ry_1, ..., ux_n, ry_n,   uy_0, -rx_0, ..., uy_n, -rx_n]
         '------------ plane a: x-z -------------'   '------- plane b: y-z -------'

In these coordinates both planes carry the same one-plane shaft and disk matrices (Mp, Kp, Gp),
so the equations of motion

    M q'' + (C + Omega G) q' + K q = F

have M = diag(Mp, Mp), G = [[0, Gp], [-Gp, 0]] (skew) and K = diag(Kp, Kp) + bearings.
Use `node_dofs` to read a global vector as per-node ux, uy, rx, ry.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._pytree import pytree_dataclass
from .elements import beam_element, disk_element
from .model import Rotor

#: standard gravity (m/s^2)
STANDARD_GRAVITY = 9.80665


@pytree_dataclass
class PlaneMatrices:
    """One-plane matrices of shaft and disks (no bearings); each (n1, n1), `f` (n1,) is the
    consistent weight distribution per unit gravity (kg)."""

    M: jax.Array
    K: jax.Array
    G: jax.Array
    f: jax.Array


@pytree_dataclass
class System:
    """Full second-order system M q'' + (C + Omega G) q' + K q = 0; each (N, N)."""

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array


def plane_matrices(rotor: Rotor) -> PlaneMatrices:
    """Assemble the one-plane shaft and disk matrices of `rotor` (jit-compatible)."""
    p = rotor.element_properties()
    elem = jax.vmap(
        lambda L, od, i, E, rho, nu: beam_element(L, od, i, E, rho, nu, timoshenko=rotor.beam == "timoshenko")
    )
    Me, Ke, Ge, fe = elem(p["length"], p["od"], p["id"], p["E"], p["rho"], p["nu"])
    rho_A = p["rho"] * jnp.pi * (p["od"] ** 2 - p["id"] ** 2) / 4.0

    n1 = 2 * rotor.n_nodes
    idx = 2 * jnp.arange(rotor.n_elements)[:, None] + jnp.arange(4)[None, :]
    rows, cols = idx[:, :, None], idx[:, None, :]
    zeros = jnp.zeros((n1, n1))
    M = zeros.at[rows, cols].add(Me)
    K = zeros.at[rows, cols].add(Ke)
    G = zeros.at[rows, cols].add(Ge)
    f = jnp.zeros(n1).at[idx].add(rho_A[:, None] * fe)

    if rotor.disks:
        nodes = jnp.array([d.node for d in rotor.disks])
        mass = jnp.stack([jnp.asarray(d.mass, dtype=float) for d in rotor.disks])
        Id = jnp.stack([jnp.asarray(d.Id, dtype=float) for d in rotor.disks])
        Ip = jnp.stack([jnp.asarray(d.Ip, dtype=float) for d in rotor.disks])
        Md, Gd = jax.vmap(disk_element)(mass, Id, Ip)
        didx = 2 * nodes[:, None] + jnp.arange(2)[None, :]
        M = M.at[didx[:, :, None], didx[:, None, :]].add(Md)
        G = G.at[didx[:, :, None], didx[:, None, :]].add(Gd)
        f = f.at[2 * nodes].add(mass)
    return PlaneMatrices(M=M, K=K, G=G, f=f)


def _bearing_arrays(rotor: Rotor):
    nodes = jnp.array([b.node for b in rotor.bearings])
    vals = {
        f: jnp.stack([jnp.asarray(getattr(b, f), dtype=float) for b in rotor.bearings])
        for f in ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx")
    }
    return nodes, vals


def assemble(rotor: Rotor) -> System:
    """Full system matrices M, C, G (per unit speed), K of `rotor` (jit-compatible)."""
    pm = plane_matrices(rotor)
    n1 = pm.M.shape[0]
    Z = jnp.zeros_like(pm.M)
    M = jnp.block([[pm.M, Z], [Z, pm.M]])
    G = jnp.block([[Z, pm.G], [-pm.G, Z]])
    K = jnp.block([[pm.K, Z], [Z, pm.K]])
    C = jnp.zeros_like(K)
    nodes, v = _bearing_arrays(rotor)
    ix, iy = 2 * nodes, n1 + 2 * nodes
    K = K.at[ix, ix].add(v["kxx"]).at[iy, iy].add(v["kyy"]).at[ix, iy].add(v["kxy"]).at[iy, ix].add(v["kyx"])
    C = C.at[ix, ix].add(v["cxx"]).at[iy, iy].add(v["cyy"]).at[ix, iy].add(v["cxy"]).at[iy, ix].add(v["cyx"])
    return System(M=M, C=C, G=G, K=K)


def isotropic_plane_system(rotor: Rotor) -> PlaneMatrices:
    """One-plane matrices with isotropic bearing stiffness (kxx + kyy) / 2 added to K.

    Valid for `structure == "isotropic"` (where kxx == kyy, so this is exact); averaging makes
    frequency derivatives with respect to kxx or kyy alone those of the circular whirl modes.
    """
    pm = plane_matrices(rotor)
    nodes, v = _bearing_arrays(rotor)
    K = pm.K.at[2 * nodes, 2 * nodes].add(0.5 * (v["kxx"] + v["kyy"]))
    return PlaneMatrices(M=pm.M, K=K, G=pm.G, f=pm.f)


def node_dofs(rotor: Rotor, q):
    """Split global vector(s) q (..., N) into per-node (ux, uy, rx, ry), each (..., n_nodes)."""
    n1 = 2 * rotor.n_nodes
    a, b = q[..., :n1], q[..., n1:]
    return a[..., 0::2], b[..., 0::2], -b[..., 1::2], a[..., 1::2]


def gravity_load(rotor: Rotor, *, g: float = STANDARD_GRAVITY, direction: str = "-y") -> jax.Array:
    """Consistent lateral weight load vector (N, N m): eq. (2.13) of Zachwieja,
    "Numerical analysis of vertical rotor dynamics of ACWW 1000 centrifuge", plus the disk weights.

    Arguments:
        g: gravitational acceleration (m/s^2).
        direction: lateral direction gravity acts in: "-y", "+y", "-x" or "+x". A vertical
            rotor (like the ACWW 1000) has no lateral gravity load at all.

    Returns:
        F, shape (N,), in the global ordering.
    """
    if direction not in ("-y", "+y", "-x", "+x"):
        from ._errors import AnalysisError

        raise AnalysisError(f"direction: must be one of -y, +y, -x, +x, got {direction!r}")
    pm = plane_matrices(rotor)
    sign = -1.0 if direction[0] == "-" else 1.0
    zero = jnp.zeros_like(pm.f)
    plane = sign * g * pm.f
    return jnp.concatenate([plane, zero]) if direction[1] == "x" else jnp.concatenate([zero, plane])


def static_deflection(rotor: Rotor, *, g: float = STANDARD_GRAVITY, direction: str = "-y") -> jax.Array:
    """Static deflection under gravity, K q = F (m, rad); returns q of shape (N,).

    The full bearing stiffness (cross-coupling included) carries the load.
    """
    K = assemble(rotor).K
    return jnp.linalg.solve(K, gravity_load(rotor, g=g, direction=direction))
