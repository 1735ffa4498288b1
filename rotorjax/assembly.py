"""Global matrices of a rotor, assembled without Python loops over elements.

Global DOF ordering (block by bending plane), n1 = `rotor.plane_size` = 2 * n_nodes + n_housings:

    q = [ux_0, ry_0, ..., ux_n, ry_n, hx_0, ..., hx_H,   uy_0, -rx_0, ..., uy_n, -rx_n, hy_0, ..., hy_H]
         '----------------- plane a: x-z ---------------'   '------------------ plane b: y-z ---------------'

(h: housing translations, after the shaft nodes in each plane). In these coordinates both planes
carry the same one-plane shaft and disk matrices (Mp, Kp, Gp), so the equations of motion

    M q'' + (C + Omega G) q' + K q = F

have M = diag(Mp, Mp) + housing masses, G = [[0, Gp], [-Gp, 0]] (skew, zero on housing DOFs)
and K = diag(Kp, Kp) + supports. The support elements (`rotorjax.model.Bearing`,
`rotorjax.model.Housing`, any registered `SupportElement`) give their own blocks at a speed;
`assemble` only places them.
Use `node_dofs` to read a global vector as per-node ux, uy, rx, ry.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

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
    """Full second-order system M q'' + (C + Omega G) q' + K q = 0; each (N, N).

    `H` (N, N) is the hysteretic (loss) stiffness of supports with a loss factor (eta k, N/m;
    None where there are none): at a whirl frequency w > 0 their stiffness is the complex
    K + i H (`complex_stiffness`), the same as a viscous damping H / w at that frequency. The
    frequency-domain solves (response, FRF, identification) and the general eigen path use it.
    """

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array
    H: jax.Array | None = None


def complex_stiffness(s) -> jax.Array:
    """K + i H of a `System` (K itself, real, where it has no hysteretic part)."""
    H = getattr(s, "H", None)
    return s.K if H is None else s.K + 1j * H


def plane_matrices(rotor: Rotor) -> PlaneMatrices:
    """Assemble the one-plane shaft and disk matrices of `rotor` (jit-compatible)."""
    p = rotor.element_properties()
    element = np.arange(rotor.n_elements)  # the element each row of p belongs to
    if rotor.is_layered:
        # concentric layers: beams of their own between the same nodes, their matrices added
        q = rotor.layer_properties()
        element = np.concatenate([element, q.pop("element")])
        p = {k: jnp.concatenate([p[k], q[k]]) for k in p}
    elem = jax.vmap(
        lambda L, od, i, E, rho, nu: beam_element(L, od, i, E, rho, nu, timoshenko=rotor.beam == "timoshenko")
    )
    if rotor.is_tapered:
        elem = jax.vmap(
            lambda L, od, i, E, rho, nu, od2, i2: beam_element(
                L, od, i, E, rho, nu, timoshenko=rotor.beam == "timoshenko", od_end=od2, id_end=i2
            )
        )
        Me, Ke, Ge, fe = elem(p["length"], p["od"], p["id"], p["E"], p["rho"], p["nu"], p["od_end"], p["id_end"])
    else:
        Me, Ke, Ge, fe = elem(p["length"], p["od"], p["id"], p["E"], p["rho"], p["nu"])
    rho_A = p["rho"] * jnp.pi * (p["od"] ** 2 - p["id"] ** 2) / 4.0

    n1 = 2 * rotor.n_nodes
    idx = 2 * element[:, None] + np.arange(4)[None, :]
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


def _pad(X, n):
    """X (m, m) in the top-left corner of an (n, n) zero matrix."""
    m = X.shape[0]
    return X if m == n else jnp.zeros((n, n), X.dtype).at[:m, :m].set(X)


def _place(A, rotor: Rotor, blocks):
    """A plus the support element blocks [(dofs, block)], one scatter per block size."""
    by_size: dict[int, list] = {}
    for dofs, block in blocks:
        by_size.setdefault(len(dofs), []).append((dofs, block))
    for items in by_size.values():
        idx = jnp.asarray([d for d, _ in items])
        vals = jnp.stack([b for _, b in items])
        A = A.at[idx[:, :, None], idx[:, None, :]].add(vals)
    return A


def support_blocks(rotor: Rotor, rpm: ArrayLike | None = None) -> list:
    """[(dofs, stiffness, damping, mass)] of every support element at the speed `rpm` (rpm;
    None: at rest)."""
    return [(s.dofs(rotor), s.stiffness(rpm), s.damping(rpm), s.mass()) for s in rotor.supports]


def assemble(rotor: Rotor, rpm: ArrayLike | None = None) -> System:
    """Full system matrices M, C, G (per unit speed), K of `rotor` with its support
    coefficients at the speed `rpm` (rpm; None: at rest), jit-compatible."""
    pm = plane_matrices(rotor)
    n1 = rotor.plane_size
    Mp, Kp, Gp = (_pad(x, n1) for x in (pm.M, pm.K, pm.G))
    Z = jnp.zeros_like(Mp)
    M = jnp.block([[Mp, Z], [Z, Mp]])
    G = jnp.block([[Z, Gp], [-Gp, Z]])
    K = jnp.block([[Kp, Z], [Z, Kp]])
    C = jnp.zeros_like(K)
    blocks = support_blocks(rotor, rpm)
    K = _place(K, rotor, [(d, k) for d, k, _, _ in blocks])
    C = _place(C, rotor, [(d, c) for d, _, c, _ in blocks])
    M = _place(M, rotor, [(d, m) for (d, _, _, m), s in zip(blocks, rotor.supports) if s.has_mass])
    lossy = [(s.dofs(rotor), s.loss_stiffness(rpm)) for s in rotor.supports if s.is_hysteretic]
    H = _place(jnp.zeros_like(K), rotor, lossy) if lossy else None
    return System(M=M, C=C, G=G, K=K, H=H)


def isotropic_plane_system(rotor: Rotor, rpm: ArrayLike | None = None) -> PlaneMatrices:
    """One-plane matrices (plane a, `rotor.plane_size` DOFs) with the isotropic support
    stiffness (kxx + kyy) / 2 (and housing mass (mx + my) / 2) at the speed `rpm` added.

    Valid for `structure == "isotropic"` (where kxx == kyy, so this is exact); averaging makes
    frequency derivatives with respect to kxx or kyy alone those of the circular whirl modes.
    """
    pm = plane_matrices(rotor)
    n1 = rotor.plane_size
    M, K, G = (_pad(x, n1) for x in (pm.M, pm.K, pm.G))
    f = jnp.zeros(n1).at[: pm.f.shape[0]].set(pm.f)

    def plane(d, X):  # the mean of the x-x and y-y blocks on the plane-a DOFs
        p = len(d) // 2
        return tuple(d[:p]), 0.5 * (X[:p, :p] + X[p:, p:])

    blocks = support_blocks(rotor, rpm)
    K = _place(K, rotor, [plane(d, k) for d, k, _, _ in blocks])
    M = _place(M, rotor, [plane(d, m) for (d, _, _, m), s in zip(blocks, rotor.supports) if s.has_mass])
    return PlaneMatrices(M=M, K=K, G=G, f=f)


def node_dofs(rotor: Rotor, q):
    """Split global vector(s) q (..., N) into per-node (ux, uy, rx, ry), each (..., n_nodes)
    (housing DOFs: `housing_dofs`)."""
    n, n1 = 2 * rotor.n_nodes, rotor.plane_size
    a, b = q[..., :n], q[..., n1 : n1 + n]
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
    f = jnp.zeros(rotor.plane_size).at[: pm.f.shape[0]].set(pm.f)
    zero = jnp.zeros_like(f)
    F = jnp.concatenate([f, zero]) if direction[1] == "x" else jnp.concatenate([zero, f])
    for s in rotor.supports:  # a support's own mass (a housing's) on its translations in the gravity direction
        if s.has_mass:
            d = np.asarray(s.dofs(rotor))
            x = np.arange(len(d)) < len(d) // 2  # its x DOFs come first, then its y DOFs
            unit = (x if direction[1] == "x" else ~x).astype(float)
            F = F.at[d].add(s.mass() @ unit)
    return sign * g * F


def static_deflection(rotor: Rotor, *, g: float = STANDARD_GRAVITY, direction: str = "-y") -> jax.Array:
    """Static deflection under gravity, K q = F (m, rad); returns q of shape (N,).

    The full support stiffness at rest (cross-coupling included) carries the load.
    """
    K = assemble(rotor).K
    return jnp.linalg.solve(K, gravity_load(rotor, g=g, direction=direction))
