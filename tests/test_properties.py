"""Properties every valid rotor has, on rotors drawn at random (hypothesis, derandomized so a run
is repeatable): M and K symmetric positive semi-definite, C symmetric positive semi-definite,
G skew-symmetric; the damped natural frequencies `rotorjax.modes` reports finite, ascending and
equal to those of an independent dense scipy solve of the state-space matrix (an overdamped
mode, whose two eigenvalues are real, at 0 Hz with damping ratio 1: a damped draw with a light
shaft has one).

Tolerances: symmetry to 1e-13 of the largest entry (measured: symmetric to the bit);
semi-definiteness to -1e-12 of the largest eigenvalue (measured: every drawn M and K definite,
smallest / largest eigenvalue >= 5.8e-9; C semi-definite, 0 for an undamped model); the
frequencies to 2e-9 relative, about 10x the largest difference from the state-space reference
measured over the drawn rotors (1.8e-10; it loses digits of the lowest modes to cond(K)).
"""

import numpy as np
import scipy.linalg
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import rotorjax as rj

SETTINGS = settings(
    max_examples=8,  # each drawn shape compiles its own programs: few examples keep this fast
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


@st.composite
def rotors(draw):
    """A valid model dict: 1-3 shaft sections (2-10 elements in all), 0-2 disks and 2 bearings
    on distinct nodes, optionally anisotropic, cross-coupled (symmetric) and damped."""
    unit = st.floats(0.0, 1.0)
    n_sections = draw(st.integers(1, 3))
    shaft, positions, z = [], [0.0], 0.0
    for _ in range(n_sections):
        length = 0.1 + 0.9 * draw(unit)
        od = 0.02 + 0.1 * draw(unit)
        elements = draw(st.integers(1, 4))
        shaft.append({"length": length, "od": od, "id": 0.8 * od * draw(unit), "elements": elements})
        positions += [z + length * (i + 1) / elements for i in range(elements)]
        z += length
    nodes = st.integers(0, len(positions) - 1)
    bearing_nodes = draw(st.lists(nodes, min_size=2, max_size=2, unique=True))
    bearings = []
    kind = draw(st.sampled_from(["isotropic", "anisotropic", "cross-coupled", "damped"]))
    for n in bearing_nodes:
        k = 10 ** (6 + 3 * draw(unit))
        b = {"at": positions[n], "kxx": k, "kyy": k}
        if kind != "isotropic":
            b["kyy"] = k * (0.5 + draw(unit))
        if kind == "cross-coupled":
            b["kxy"] = b["kyx"] = 0.3 * k * draw(unit)  # symmetric and small: K stays definite
        if kind == "damped":
            b["cxx"], b["cyy"] = 1e3 * draw(unit) + 1.0, 1e3 * draw(unit) + 1.0
        bearings.append(b)
    disks = [
        {
            "at": positions[draw(nodes)],
            "mass": 1 + 200 * draw(unit),
            "Id": 0.01 + 20 * draw(unit),
            "Ip": 0.01 + 30 * draw(unit),
        }
        for _ in range(draw(st.integers(0, 2)))
    ]
    material = {"E": 7e10 + 1.5e11 * draw(unit), "rho": 2700 + 5300 * draw(unit), "nu": 0.25 + 0.1 * draw(unit)}
    beam = draw(st.sampled_from(["rayleigh", "timoshenko"]))
    return {"beam": beam, "material": {"m": material}, "shaft": shaft, "disk": disks, "bearing": bearings}


def symmetric_psd(A, name):
    A = np.asarray(A)
    scale = np.max(np.abs(A))
    assert np.max(np.abs(A - A.T)) <= 1e-13 * scale, name
    if scale > 0:
        lam = np.linalg.eigvalsh(0.5 * (A + A.T))
        assert lam.min() >= -1e-12 * lam.max(), (name, lam.min(), lam.max())


#: a damped draw with an overdamped mode (eigenvalues -8.9e4 and -507 1/s): its first entry is 0 Hz
OVERDAMPED = {
    "beam": "rayleigh",
    "material": {"m": {"E": 7e10, "rho": 2700.0, "nu": 0.25}},
    "shaft": [{"length": 0.1, "od": 0.02, "id": 0.0, "elements": 1}],
    "disk": [],
    "bearing": [
        {"at": 0.0, "kxx": 1e6, "kyy": 5e5, "cxx": 1.0, "cyy": 1.0},
        {"at": 0.1, "kxx": 1e6, "kyy": 5e5, "cxx": 1.0, "cyy": 1001.0},
    ],
}


#: a thin 1 m span beside a stiff 0.1 m one: the state matrix's eigenvalues lose 3e-9 at 2.77 Hz
THIN_SPAN = {
    "beam": "rayleigh",
    "material": {"m": {"E": 7e10, "rho": 2700.0, "nu": 0.25}},
    "shaft": [
        {"length": 0.1, "od": 0.02, "id": 0.0, "elements": 1},
        {"length": 1.0, "od": 0.02, "id": 0.0, "elements": 1},
        {"length": 0.1, "od": 0.12, "id": 0.0, "elements": 1},
    ],
    "disk": [],
    "bearing": [{"at": 0.0, "kxx": 1e6, "kyy": 1e6}, {"at": 0.1, "kxx": 1e6, "kyy": 1e6}],
}


@SETTINGS
@given(model=rotors(), rpm=st.sampled_from([0.0, 1800.0, 6000.0]))
@example(model=OVERDAMPED, rpm=0.0)
@example(model=THIN_SPAN, rpm=0.0)
def test_matrices_and_frequencies(model, rpm):
    rotor = rj.rotor_from_dict(model)
    s = rj.assemble(rotor)
    symmetric_psd(s.M, "M")
    symmetric_psd(s.K, "K")
    symmetric_psd(s.C, "C")
    G = np.asarray(s.G)
    assert np.max(np.abs(G + G.T)) <= 1e-13 * max(np.max(np.abs(G)), 1e-300), "G"

    count = min(6, rotor.n_dof)
    m = rj.modes(rotor, rpm, count=count, reduction="full")
    f = np.asarray(m.frequency_hz)
    assert f.shape == (count,) and np.all(np.isfinite(f)) and np.all(f >= 0)
    assert np.all(np.diff(f) >= 0)
    # an overdamped mode (a pair of real eigenvalues) is reported at 0 Hz with damping ratio 1
    np.testing.assert_allclose(np.asarray(m.damping_ratio)[f == 0], 1.0, rtol=1e-12)

    # independent reference: the dense state-space matrix of M q'' + (C + Omega G) q' + K q = 0
    M, C, K = np.asarray(s.M), np.asarray(s.C), np.asarray(s.K)
    omega = rpm * np.pi / 30
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ (C + omega * G)]])
    lam = scipy.linalg.eigvals(A)
    ref = np.sort(lam.imag)[n:][:count] / (2 * np.pi)  # the n largest Im: one per mode, 0 if overdamped
    if rpm == 0.0 and not np.any(C):
        # undamped at rest: the symmetric-definite pencil M q = mu K q (scipy's dsygvd), the
        # reference that does not lose the low modes of a badly conditioned model (the
        # non-symmetric state matrix of a thin 1 m span beside a stiff 0.1 m one is 3e-9 off at
        # 2.77 Hz; 40-digit arithmetic agrees with this one and with rotorjax to 4e-11)
        ref = np.sort(1.0 / np.sqrt(scipy.linalg.eigh(M, 0.5 * (K + K.T), eigvals_only=True)))[:count] / (2 * np.pi)
    np.testing.assert_allclose(f, ref, rtol=2e-9)
