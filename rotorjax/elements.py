"""Element matrices, derived from the energies by exact Gauss quadrature of the shape functions.

A shaft element is written in ONE bending plane, the x-z plane, with nodal degrees of freedom
`[u_1, t_1, u_2, t_2]` (displacement and bending slope; `t = du/dz` for a Rayleigh beam).
The shaft is axisymmetric, so the y-z plane carries identical matrices in the coordinates
`[uy, -rx]` (see `rotorjax.assembly`). From the energies of Zachwieja,
"Numerical analysis of vertical rotor dynamics of ACWW 1000 centrifuge" (eqs. 2.8, 2.9, 2.12),
extended by shear for Timoshenko,

    T = 1/2 rho A int(u'^2) + 1/2 rho I int(t'^2) + rho (2 I) Omega int(gyroscopic coupling)
    U = 1/2 E I int((dt/dz)^2) + 1/2 kappa G A int((du/dz - t)^2)

the one-plane element matrices are

    M = rho A int(Nu^T Nu) + rho I int(Nt^T Nt)   (translational + rotary inertia)
    K = E I int(Nt'^T Nt') + kappa G A int((Nu' - Nt)^T (Nu' - Nt))
    G = 2 rho I int(Nt^T Nt)                      (polar inertia per length = 2 rho I)

with the interdependent (Hermite for phi = 0) shape functions of a Timoshenko beam,
phi = 12 E I / (kappa G A L^2). Nothing is transcribed from printed matrices; the tests
compare the results with the classical closed forms.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

# 4-point Gauss-Legendre on [0, 1]: exact for polynomials up to degree 7 (integrands here <= 6)
_gx, _gw = np.polynomial.legendre.leggauss(4)
GAUSS_XI = jnp.asarray((_gx + 1.0) / 2.0)
GAUSS_W = jnp.asarray(_gw / 2.0)


def section_properties(od, idia):
    """Area A (m^2) and diametral second moment I (m^4) of a hollow circular section."""
    A = jnp.pi * (od**2 - idia**2) / 4.0
    I = jnp.pi * (od**4 - idia**4) / 64.0
    return A, I


def cowper_shear_coefficient(od, idia, nu):
    """Cowper's (1966) shear coefficient of a hollow circular section, m = id / od."""
    m2 = (idia / od) ** 2
    return 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / ((7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2)


def shape_functions(xi, L, phi):
    """Displacement and slope shape functions and their z-derivatives at `xi` in [0, 1].

    Returns:
        (Nu, dNu, Nt, dNt), each of shape (4,), for DOFs [u_1, t_1, u_2, t_2].
    """
    d = 1.0 + phi
    Nu = jnp.stack(
        [
            (1 - 3 * xi**2 + 2 * xi**3 + (1 - xi) * phi) / d,
            L * (xi - 2 * xi**2 + xi**3 + (xi - xi**2) * phi / 2) / d,
            (3 * xi**2 - 2 * xi**3 + xi * phi) / d,
            L * (-(xi**2) + xi**3 - (xi - xi**2) * phi / 2) / d,
        ]
    )
    dNu = (
        jnp.stack(
            [
                (-6 * xi + 6 * xi**2 - phi) / d,
                L * (1 - 4 * xi + 3 * xi**2 + (1 - 2 * xi) * phi / 2) / d,
                (6 * xi - 6 * xi**2 + phi) / d,
                L * (-2 * xi + 3 * xi**2 - (1 - 2 * xi) * phi / 2) / d,
            ]
        )
        / L
    )
    Nt = jnp.stack(
        [
            6 * (xi**2 - xi) / (L * d),
            (1 - 4 * xi + 3 * xi**2 + (1 - xi) * phi) / d,
            -6 * (xi**2 - xi) / (L * d),
            (3 * xi**2 - 2 * xi + xi * phi) / d,
        ]
    )
    dNt = (
        jnp.stack(
            [
                6 * (2 * xi - 1) / (L * d),
                (-4 + 6 * xi - phi) / d,
                -6 * (2 * xi - 1) / (L * d),
                (6 * xi - 2 + phi) / d,
            ]
        )
        / L
    )
    return Nu, dNu, Nt, dNt


def _gram(a, b, L):
    """int over the element of a b^T: L * sum_g w_g a(xi_g) b(xi_g)^T for (4, P) arrays of
    shape functions at the P Gauss points. With a = b it is formed as (a sqrt(w)) (a sqrt(w))^T,
    whose (i, j) and (j, i) entries are the same products summed in the same order: exactly
    symmetric."""
    sw = jnp.sqrt(GAUSS_W)
    return L * ((a * sw) @ (b * sw).T)


def beam_element(L, od, idia, E, rho, nu, *, timoshenko: bool):
    """One-plane matrices of a shaft element.

    Arguments:
        L, od, idia: length, outer and inner diameter (m).
        E, rho, nu: Young's modulus (Pa), density (kg/m^3), Poisson's ratio.
        timoshenko: include shear deformation (Cowper's coefficient); else Rayleigh.

    Returns:
        (M, K, G, f): 4x4 mass, stiffness and gyroscopic (per unit speed) matrices and the
        4-vector int(Nu) (m) from which the gravity load is formed.
    """
    A, I = section_properties(od, idia)
    if timoshenko:
        kappa = cowper_shear_coefficient(od, idia, nu)
        G_shear = E / (2.0 * (1.0 + nu))
        kGA = kappa * G_shear * A
        phi = 12.0 * E * I / (kGA * L**2)
    else:
        kGA = None
        phi = jnp.zeros_like(L)

    # all shape functions at all Gauss points at once: (4 DOFs, 4 points) each
    Nu, dNu, Nt, dNt = shape_functions(GAUSS_XI, L, phi)
    rotary = _gram(Nt, Nt, L)
    M = rho * A * _gram(Nu, Nu, L) + rho * I * rotary
    K = E * I * _gram(dNt, dNt, L)
    if timoshenko:
        g = dNu - Nt
        K = K + kGA * _gram(g, g, L)
    G = 2.0 * rho * I * rotary
    f = L * (Nu @ GAUSS_W)
    return M, K, G, f


def disk_element(mass, Id, Ip):
    """One-plane 2x2 matrices of a rigid disk at a node, DOFs [u, t]: (M, G)."""
    z = jnp.zeros_like(mass)
    M = jnp.array([[mass, z], [z, Id]])
    G = jnp.array([[z, z], [z, Ip]])
    return M, G
