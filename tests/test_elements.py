"""Element matrices against the classical closed forms, and properties of the assembled system.

Expected matrices are written out here from the textbook formulas for a beam element with
nodal DOFs [u1, t1, u2, t2], t = du/dz (Przemieniecki, "Theory of Matrix Structural Analysis",
1968, ch. 11; the paper's printed matrices carry sign typos and are not used).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.assembly import assemble as _assemble
from rotorjax.assembly import gravity_load, static_deflection
from rotorjax.elements import beam_element, cowper_shear_coefficient, disk_element

assemble = jax.jit(_assemble)  # one compile instead of op-by-op dispatch

L, OD, ID, E, RHO, NU = 0.13, 0.07, 0.02, 2.1e11, 7850.0, 0.3
A = np.pi * (OD**2 - ID**2) / 4
I = np.pi * (OD**4 - ID**4) / 64


def consistent_mass(L):
    return (
        np.array(
            [
                [156, 22 * L, 54, -13 * L],
                [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                [54, 13 * L, 156, -22 * L],
                [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
            ]
        )
        / 420
        * L
    )


def rotary_inertia(L):
    return np.array(
        [
            [36, 3 * L, -36, 3 * L],
            [3 * L, 4 * L**2, -3 * L, -(L**2)],
            [-36, -3 * L, 36, -3 * L],
            [3 * L, -(L**2), -3 * L, 4 * L**2],
        ]
    ) / (30 * L)


def timoshenko_stiffness(L, EI, p):
    return (
        EI
        / ((1 + p) * L**3)
        * np.array(
            [
                [12, 6 * L, -12, 6 * L],
                [6 * L, (4 + p) * L**2, -6 * L, (2 - p) * L**2],
                [-12, -6 * L, 12, -6 * L],
                [6 * L, (2 - p) * L**2, -6 * L, (4 + p) * L**2],
            ]
        )
    )


def timoshenko_mass(L, p):
    """Translational and rotary consistent mass of the interdependent-interpolation element."""
    a2 = (1 + p) ** 2
    m11, m13 = 156 + 294 * p + 140 * p**2, 54 + 126 * p + 70 * p**2
    m12, m14 = (22 + 38.5 * p + 17.5 * p**2) * L, -(13 + 31.5 * p + 17.5 * p**2) * L
    m22, m24 = (4 + 7 * p + 3.5 * p**2) * L**2, -(3 + 7 * p + 3.5 * p**2) * L**2
    m23 = (13 + 31.5 * p + 17.5 * p**2) * L
    Mt = (
        L
        / (420 * a2)
        * np.array([[m11, m12, m13, m14], [m12, m22, m23, m24], [m13, m23, m11, -m12], [m14, m24, -m12, m22]])
    )
    r12, r22, r24 = (3 - 15 * p) * L, (4 + 5 * p + 10 * p**2) * L**2, (-1 - 5 * p + 5 * p**2) * L**2
    Mr = (
        1
        / (30 * a2 * L)
        * np.array([[36, r12, -36, r12], [r12, r22, -r12, r24], [-36, -r12, 36, -r12], [r12, r24, -r12, r22]])
    )
    return Mt, Mr


def rel(a, b):
    return np.abs(np.asarray(a) - b).max() / np.abs(b).max()


def element(timoshenko, L=L, od=OD, idia=ID, nu=NU):
    return [np.asarray(x) for x in beam_element(jnp.asarray(L), od, idia, E, RHO, nu, timoshenko=timoshenko)]


def test_rayleigh_element_equals_closed_forms():
    M, K, G, f = element(False)
    Mr = RHO * I * rotary_inertia(L)
    assert rel(M, RHO * A * consistent_mass(L) + Mr) < 1e-14
    K_eb = (
        E
        * I
        / L**3
        * np.array(
            [
                [12, 6 * L, -12, 6 * L],
                [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                [-12, -6 * L, 12, -6 * L],
                [6 * L, 2 * L**2, -6 * L, 4 * L**2],
            ]
        )
    )
    assert rel(K, K_eb) < 1e-14
    assert rel(G, 2.0 * Mr) < 1e-14  # polar inertia per length 2 rho I
    assert rel(f, np.array([L / 2, L**2 / 12, L / 2, -(L**2) / 12])) < 1e-14  # int(Nu): consistent load
    for X in (M, K, G):
        np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-15 * np.abs(X).max())
    # rigid-body motions carry no strain energy: translation [1,0,1,0] and rotation [0,1,L,1]
    assert np.abs(K @ np.array([1.0, 0, 1.0, 0])).max() < 1e-12 * np.abs(K).max()
    assert np.abs(K @ np.array([0.0, 1.0, L, 1.0])).max() < 1e-12 * np.abs(K).max()


def test_timoshenko_element_equals_closed_forms():
    M, K, G, _ = element(True)
    kappa = float(cowper_shear_coefficient(OD, ID, NU))
    m2 = (ID / OD) ** 2  # Cowper (1966), hollow circular section
    assert kappa == pytest.approx(
        6 * (1 + NU) * (1 + m2) ** 2 / ((7 + 6 * NU) * (1 + m2) ** 2 + (20 + 12 * NU) * m2), rel=1e-15
    )
    assert float(cowper_shear_coefficient(OD, 0.0, NU)) == pytest.approx(6 * (1 + NU) / (7 + 6 * NU), rel=1e-15)
    phi = 12 * E * I / (kappa * E / (2 * (1 + NU)) * A * L**2)
    assert phi > 0.5  # a short thick element: shear matters, the test has teeth
    assert rel(K, timoshenko_stiffness(L, E * I, phi)) < 1e-14
    Mt, Mr = timoshenko_mass(L, phi)
    assert rel(M, RHO * A * Mt + RHO * I * Mr) < 1e-14
    assert rel(G, 2 * RHO * I * Mr) < 1e-14


def test_timoshenko_tends_to_rayleigh_as_phi_vanishes():
    """On a slender element phi ~ (od / L)^2 -> 0 and every entry approaches Rayleigh's, with a
    difference of first order in phi (the closed forms' coefficients are at most ~ 15 phi)."""
    Le = 20.0
    kappa = float(cowper_shear_coefficient(OD, ID, NU))
    phi = 12 * E * I / (kappa * E / (2 * (1 + NU)) * A * Le**2)
    assert phi < 1e-4
    for X_r, X_t in zip(element(False, L=Le)[:3], element(True, L=Le)[:3]):
        nz = np.abs(X_r) > 0
        d = np.abs(X_t - X_r)[nz] / np.abs(X_r)[nz]
        assert 0.1 * phi < d.max() < 20 * phi
        assert np.all(X_t[~nz] == 0)


def test_disk_element():
    M, G = [np.asarray(x) for x in disk_element(jnp.asarray(12.0), jnp.asarray(0.3), jnp.asarray(0.5))]
    np.testing.assert_array_equal(M, [[12.0, 0.0], [0.0, 0.3]])
    np.testing.assert_array_equal(G, [[0.0, 0.0], [0.0, 0.5]])


MODEL = {
    "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}, "alu": {"E": 7e10, "rho": 2700.0, "nu": 0.33}},
    "shaft": [
        {"length": 0.3, "od": 0.06, "id": 0.01, "material": "steel", "elements": 3},
        {"length": 0.4, "od": 0.05, "material": "alu", "elements": 4},
    ],
    "disk": [{"name": "d", "at": 0.7, "mass": 10.0, "Id": 0.05, "Ip": 0.09}],
    "bearing": [
        {"name": "a", "at": 0.0, "kxx": 3e7, "kyy": 1e7, "kxy": 2e6, "kyx": 2e6},
        {"name": "b", "at": 0.3, "kxx": 2e7, "kyy": 2e7, "cxx": 50.0},
    ],
}


@pytest.mark.parametrize("beam", ["rayleigh", "timoshenko"])
def test_full_system_properties(beam):
    rotor = rj.rotor_from_dict(dict(MODEL, beam=beam))
    s = assemble(rotor)
    M, C, G, K = (np.asarray(x) for x in (s.M, s.C, s.G, s.K))
    assert M.shape == (rotor.n_dof, rotor.n_dof) == (32, 32)
    for X in (M, K):
        np.testing.assert_array_equal(X, X.T)
        assert np.linalg.eigvalsh(X).min() > 0
    np.testing.assert_array_equal(G, -G.T)
    assert np.abs(G).max() > 0
    # documented layout: ux_i at 2 i, uy_i at n1 + 2 i; bearing "a" on node 0, "b" on node 3
    n1 = 2 * rotor.n_nodes
    zero = {f: 0.0 for f in rj.model.BEARING_FIELDS}  # same static structure: no recompile
    shaft_only = rotor.replace(bearings=tuple(dataclasses.replace(b, **zero) for b in rotor.bearings))
    dK = K - np.asarray(assemble(shaft_only).K)
    expect = np.zeros_like(dK)
    expect[0, 0], expect[n1, n1], expect[0, n1], expect[n1, 0] = 3e7, 1e7, 2e6, 2e6
    expect[6, 6] = expect[n1 + 6, n1 + 6] = 2e7
    np.testing.assert_array_equal(dK, expect)
    assert C[6, 6] == 50.0 and np.count_nonzero(C) == 1
    # total translational mass in each plane = shaft + disk mass (rigid translation)
    t = np.zeros(rotor.n_dof)
    t[0:n1:2] = 1.0
    shaft_mass = 7850.0 * 0.3 * np.pi * (0.06**2 - 0.01**2) / 4 + 2700.0 * 0.4 * np.pi * 0.05**2 / 4
    assert t @ M @ t == pytest.approx(shaft_mass + 10.0, rel=1e-13)


def test_static_deflection_of_simply_supported_shaft_under_gravity():
    """Hermite elements with consistent loads are nodally exact for a uniform load:
    u(z) = w z (L^3 - 2 L z^2 + z^3) / (24 EI), plus the rigid drop R / k on equal springs."""
    Ls, d, kb, ne = 2.0, 0.05, 1e9, 8
    rotor = rj.rotor_from_dict(
        {
            "material": {"s": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
            "shaft": [{"length": Ls, "od": d, "elements": ne}],
            "bearing": [{"at": 0.0, "kxx": kb, "kyy": kb}, {"at": Ls, "kxx": kb, "kyy": kb}],
        }
    )
    g = 9.80665
    w = 7850.0 * np.pi * d**2 / 4 * g  # N/m
    EI = 2.1e11 * np.pi * d**4 / 64
    z = np.linspace(0, Ls, ne + 1)
    exact = -(w * z * (Ls**3 - 2 * Ls * z**2 + z**3) / (24 * EI) + w * Ls / 2 / kb)
    F = np.asarray(jax.jit(gravity_load)(rotor))
    n1 = 2 * rotor.n_nodes
    assert F[n1::2].sum() == pytest.approx(-w * Ls, rel=1e-14) and np.abs(F[:n1]).max() == 0
    q = np.asarray(jax.jit(static_deflection)(rotor))
    np.testing.assert_allclose(q[n1::2], exact, rtol=1e-10, atol=1e-12 * np.abs(exact).max())
    assert np.abs(q[:n1]).max() == 0.0
    with pytest.raises(rj.RotorjaxError, match=r"direction.*'z'"):
        gravity_load(rotor, direction="z")
