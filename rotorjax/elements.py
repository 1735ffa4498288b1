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

# 5-point Gauss-Legendre on [0, 1]: exact for polynomials up to degree 9. The integrands are
# products of two cubic (or quadratic, or linear) shape functions with the section's area
# (quadratic in z on a conical element) or second moment (quartic): degree <= 8.
GAUSS_POINTS = 5
_gx, _gw = np.polynomial.legendre.leggauss(GAUSS_POINTS)
GAUSS_XI = (_gx + 1.0) / 2.0  # numpy float64: a jnp array made at import would follow the
GAUSS_W = _gw / 2.0  # user's x64 setting (float32 with x64 off)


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


def _weighted_gram(a, b, L, weight):
    """int over the element of weight(z) a b^T for (4, P) arrays of shape functions and the
    weight at the P Gauss points: L * sum_g w_g weight_g a(xi_g) b(xi_g)^T. With a = b it is
    formed as (a s) (a s)^T, s = sqrt(w weight), whose (i, j) and (j, i) entries are the same
    products summed in the same order: exactly symmetric."""
    sw = jnp.sqrt(GAUSS_W * weight)
    return L * ((a * sw) @ (b * sw).T)


def beam_element(L, od, idia, E, rho, nu, *, timoshenko: bool, od_end=None, id_end=None):
    """One-plane matrices of a shaft element, uniform or conical.

    A conical element's diameters vary linearly from (od, idia) to (od_end, id_end), so its
    area A(z) and second moment I(z) are polynomials of degree 2 and 4 along it; the 5-point
    Gauss rule integrates them times the shape-function products exactly. For a Timoshenko
    conical element the shear parameter phi (and so the shape functions) uses the section at
    mid-length, as ROSS does.

    Arguments:
        L, od, idia: length, outer and inner diameter (m) (at the start of a conical element).
        E, rho, nu: Young's modulus (Pa), density (kg/m^3), Poisson's ratio.
        timoshenko: include shear deformation (Cowper's coefficient); else Rayleigh.
        od_end, id_end: diameters at the element's end (m); None: uniform.

    Returns:
        (M, K, G, f): 4x4 mass, stiffness and gyroscopic (per unit speed) matrices and the
        4-vector int(Nu A(z) / A(0)) (m; int(Nu) for a uniform element) from which the gravity
        load rho A(0) f is formed.
    """
    od_end = od if od_end is None else od_end
    id_end = idia if id_end is None else id_end
    A0, _ = section_properties(od, idia)
    # diameters, area and second moment at the Gauss points (P,)
    A_g, I_g = section_properties(od + (od_end - od) * GAUSS_XI, idia + (id_end - idia) * GAUSS_XI)
    if timoshenko:
        od_m, id_m = 0.5 * (od + od_end), 0.5 * (idia + id_end)
        A_m, I_m = section_properties(od_m, id_m)
        kappa = cowper_shear_coefficient(od_m, id_m, nu)
        G_shear = E / (2.0 * (1.0 + nu))
        phi = 12.0 * E * I_m / (kappa * G_shear * A_m * L**2)
    else:
        phi = jnp.zeros_like(L)

    # all shape functions at all Gauss points at once: (4 DOFs, P points) each
    Nu, dNu, Nt, dNt = shape_functions(GAUSS_XI, L, phi)
    rotary = _weighted_gram(Nt, Nt, L, I_g)
    M = rho * _weighted_gram(Nu, Nu, L, A_g) + rho * rotary
    K = E * _weighted_gram(dNt, dNt, L, I_g)
    if timoshenko:
        g = dNu - Nt
        K = K + kappa * G_shear * _weighted_gram(g, g, L, A_g)
    G = 2.0 * rho * rotary
    f = L * (Nu @ (GAUSS_W * A_g / A0))
    return M, K, G, f


def disk_element(mass, Id, Ip):
    """One-plane 2x2 matrices of a rigid disk at a node, DOFs [u, t]: (M, G)."""
    z = jnp.zeros_like(mass)
    M = jnp.array([[mass, z], [z, Id]])
    G = jnp.array([[z, z], [z, Ip]])
    return M, G
