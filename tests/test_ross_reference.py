"""rotorjax against ROSS 3.1.0 on every case of tests/data/ross_reference.json.

The data were produced by benchmarks/ross/make_reference.py in ROSS's own environment (ROSS is
not a dependency). Each case is rebuilt here from the model the file records, and compared on
every solver path the model allows:

* damped natural frequencies, undamped natural frequencies |lambda| and damping ratios of the 8
  lowest lateral modes, against ROSS's assembled M, K, C, G solved by the script
  (`lateral_eig_check`, the best-conditioned of ROSS's numbers) and against ROSS's own
  `run_modal` (ARPACK on the 6-DOF state matrix, less accurate for the higher modes);
* whirl directions wherever ROSS names one (not at rest, not its "Mixed" anisotropic modes);
* the 1X and 2X crossings of the lateral modes (ROSS's frequencies, Brent to 1e-7 rpm) against
  `critical_speeds`;
* the element matrices of single shaft elements, and the bearing cross-coupling convention.

Measured agreement (maximum over all cases, speeds, modes and solver paths): frequencies 9.4e-11
relative to `lateral_eig_check`, 2.7e-7 to `run_modal`; damping ratios 5.9e-11 absolute and
1.0e-7 relative where the ratio is 5e-5 (the eigenvalue's real part is 1e-11 of its modulus);
crossings 1.2e-7 relative; element matrices 1e-15 of their largest entry.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import rotorjax as rj
from rotorjax.assembly import assemble
from rotorjax.elements import beam_element, cowper_shear_coefficient, section_properties

DATA = json.loads((Path(__file__).parent / "data" / "ross_reference.json").read_text())
CASES = DATA["cases"]
MATERIAL = DATA["material"]
N_LATERAL = 8

# tolerances: about 10x the agreement measured (module docstring)
FREQ_RTOL = 1e-9  # against lateral_eig_check
RUN_MODAL_RTOL = 3e-6  # against run_modal (its higher lateral modes are only good to ~1e-7)
ZETA_ATOL = 5e-10  # absolute: the error of -Re(lambda)/|lambda| follows that of lambda
CROSSING_RTOL = 1.2e-6
ELEMENT_RTOL = 1e-13  # of the largest entry

PATHS = ("isotropic", "hermitian", "general")


def rotor_of(case):
    """The rotorjax model of a ROSS case, from what the data file records about it."""
    m = case["model"]
    return rj.rotor_from_dict(
        {
            "name": m["element"],
            "beam": m["element"],
            "material": {"steel": {"E": MATERIAL["E"], "rho": MATERIAL["rho"], "nu": MATERIAL["Poisson"]}},
            "shaft": [
                {"length": s["length"], "od": s["od"], "id": s["id"], "elements": s["n_elements"]}
                for s in m["shaft_sections"]
            ],
            "disk": [
                {"name": d["tag"], "at": d["z"], "mass": d["m"], "Id": d["Id"], "Ip": d["Ip"]} for d in m["disks"]
            ],
            "bearing": [
                {"name": f"b{i}", "at": b["z"], **{k: v for k, v in b.items() if k not in ("z", "node")}}
                for i, b in enumerate(m["bearings"])
            ],
        }
    )


def paths_of(name):
    structure = rotor_of(CASES[name]).structure
    return PATHS[PATHS.index(structure) :]


MODAL = [
    pytest.param(name, i, solver, id=f"{name}-{e['speed_rpm']:g}rpm-{solver}")
    for name, case in CASES.items()
    for i, e in enumerate(case["modal"])
    for solver in paths_of(name)
]
CROSSINGS = [
    pytest.param(name, order, solver, id=f"{name}-{order}X-{solver}")
    for name, case in CASES.items()
    for order in (1, 2)
    if f"crossings_{order}x" in case
    for solver in paths_of(name)
]


def test_the_data_cover_every_path_and_asymmetric_cross_coupling():
    structures = {name: rotor_of(c).structure for name, c in CASES.items()}
    assert set(structures.values()) == set(PATHS), structures
    asym = [
        c["model"]["bearings"][0]
        for c in CASES.values()
        if c["model"]["bearings"][0].get("kxy", 0.0) != c["model"]["bearings"][0].get("kyx", 0.0)
        and c["model"]["bearings"][0].get("cxy", 0.0) != c["model"]["bearings"][0].get("cyx", 0.0)
        and c["model"]["bearings"][0].get("cxx", 0.0) > 0
    ]
    assert asym, "no case with kxy != kyx, cxy != cyx and damping"
    assert DATA["generator"]["ross_version"] == "3.1.0"


@pytest.mark.parametrize("name, index, solver", MODAL)
def test_modes_match_ross(name, index, solver):
    case = CASES[name]
    entry = case["modal"][index]
    rotor = rotor_of(case)
    m = rj.modes(rotor, entry["speed_rpm"], count=N_LATERAL, solver=solver, reduction="full")
    assert m.solver == solver and m.method == "full"

    ref = entry["lateral_eig_check"]
    np.testing.assert_allclose(m.frequency_hz, ref["wd_hz"], rtol=FREQ_RTOL, atol=0)
    np.testing.assert_allclose(np.abs(m.eigenvalue) / (2 * np.pi), ref["wn_hz"], rtol=FREQ_RTOL, atol=0)
    np.testing.assert_allclose(m.damping_ratio, ref["damping_ratio"], rtol=0, atol=ZETA_ATOL)
    # ROSS's own solver, on the 6-DOF model with its torsional and axial modes
    np.testing.assert_allclose(m.frequency_hz, entry["lateral"]["wd_hz"], rtol=RUN_MODAL_RTOL, atol=0)

    if entry["speed_rpm"] > 0:  # at rest ROSS labels degenerate pairs arbitrarily
        ross_whirl = [w.lower() for w in entry["lateral"]["whirl"]]
        ours = m.whirl_labels()
        named = [i for i, w in enumerate(ross_whirl) if w in ("forward", "backward")]
        assert len(named) >= (1 if case["model"]["bearings"][0]["kxx"] != case["model"]["bearings"][0]["kyy"] else 8)
        assert [ours[i] for i in named] == [ross_whirl[i] for i in named], (ours, ross_whirl)


@pytest.mark.parametrize("name, order, solver", CROSSINGS)
def test_crossings_match_ross(name, order, solver):
    """Critical speeds (rotorjax: one eigenproblem in Omega^2) against ROSS's frequencies
    crossing order x speed (bracketing and Brent on run_modal), lateral modes only."""
    case = CASES[name]
    ref = [c for c in case[f"crossings_{order}x"] if c["mode_type"] == "Lateral"]
    max_rpm = 12000.0
    c = rj.critical_speeds(rotor_of(case), order=float(order), max_rpm=max_rpm, solver=solver, reduction="full")
    got = c.listed()
    assert len(got) == len(ref) >= 5, (got, ref)
    np.testing.assert_allclose([s for s, _ in got], [r["speed_rpm"] for r in ref], rtol=CROSSING_RTOL, atol=0)
    for (_, whirl), r in zip(got, ref):
        if r["whirl"] in ("Forward", "Backward"):
            assert whirl == r["whirl"].lower()


@pytest.mark.parametrize("name", list(DATA["element_matrices"]))
def test_element_matrices_match_ross(name):
    """ROSS's 12x12 element [x0, y0, z0, alpha0, beta0, theta0, x1, ...] (alpha = rx,
    beta = ry) restricted to rotorjax's planes: a = [ux, ry], b = [uy, -rx]."""
    el = DATA["element_matrices"][name]
    E, rho, nu = MATERIAL["E"], MATERIAL["rho"], MATERIAL["Poisson"]
    A, I = section_properties(el["od"], el["id"])
    np.testing.assert_allclose([A, I], [el["A"], el["Ie"]], rtol=1e-14)
    np.testing.assert_allclose(rho * A * el["L"], el["mass"], rtol=1e-14)
    if el["shear_effects"]:
        kappa = cowper_shear_coefficient(el["od"], el["id"], nu)
        np.testing.assert_allclose(kappa, el["kappa"], rtol=1e-14)
        phi = 12 * E * I / (kappa * MATERIAL["G_s"] * A * el["L"] ** 2)
        np.testing.assert_allclose(phi, el["phi"], rtol=1e-13)
    Mp, Kp, Gp, _ = (
        np.asarray(x) for x in beam_element(el["L"], el["od"], el["id"], E, rho, nu, timoshenko=el["shear_effects"])
    )
    a, b = [0, 4, 6, 10], [1, 3, 7, 9]
    s = np.array([1.0, -1.0, 1.0, -1.0])  # b-plane rotation is -alpha
    M, K, G = (np.asarray(el[k]) for k in ("M", "K", "G"))

    def close(got, want):
        np.testing.assert_allclose(got, want, rtol=0, atol=ELEMENT_RTOL * np.max(np.abs(want)))

    for R, X in ((M, Mp), (K, Kp)):
        close(R[np.ix_(a, a)], X)
        close(s[:, None] * R[np.ix_(b, b)] * s[None, :], X)
        close(R[np.ix_(a, b)], 0 * X)
    # global G = [[0, Gp], [-Gp, 0]] in (a, b) coordinates
    close(G[np.ix_(a, b)] * s[None, :], Gp)
    close(s[:, None] * G[np.ix_(b, a)], -Gp)


@pytest.mark.parametrize("name", [n for n, c in CASES.items() if "ross_bearing_matrices" in c])
def test_bearing_cross_coupling_convention_matches_ross(name):
    """ROSS's global K[x, y] at a bearing node is kxy (both codes solve M q'' + ... + K q = 0, so
    the force in x is -kxy y): rotorjax's assembled matrices hold the same entries there."""
    case = CASES[name]
    rotor = rotor_of(case)
    s = assemble(rotor)
    n1 = 2 * rotor.n_nodes
    for b in case["ross_bearing_matrices"]["bearings"]:
        ix, iy = 2 * b["node"], n1 + 2 * b["node"]
        np.testing.assert_array_equal([s.K[ix, iy], s.K[iy, ix]], b["global_K_xy_yx"])
        np.testing.assert_array_equal([s.C[ix, iy], s.C[iy, ix]], b["global_C_xy_yx"])
        np.testing.assert_array_equal(np.asarray(b["element_K_xy"])[[0, 1], [1, 0]], b["global_K_xy_yx"])
