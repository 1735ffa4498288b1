"""Supports as classes: a new support type is one `SupportElement` class registered by its
model-file table. The type here (`Mount`, an orthotropic spring with isotropic damping from a
shaft node to the ground) lives in this file only: reading, assembly, value paths, the solver
path, identification's parameters and its x/y mirror all find it through the registry."""

import dataclasses
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax._pytree import pytree_dataclass, static
from rotorjax.examples import EXAMPLES
from rotorjax.model import Field, SupportElement, register_support, support_type, unregister_support
from rotorjax.model._support_base import block, same, zero


@pytree_dataclass
class Mount(SupportElement):
    """An elastomer mount from a shaft node to the ground: stiffness kx, ky (N/m), damping c
    (N s/m) in both directions, no cross-coupling."""

    kx: float
    ky: float
    node: int = static()
    c: float = 0.0
    name: str = static(default="")

    table = "mount"
    fields = (
        Field("kx", "N/m", "mount stiffness in x", low=0.0),
        Field("ky", "N/m", "mount stiffness in y", low=0.0),
        Field("c", "N s/m", "mount damping", low=0.0),
    )
    mirror = {"kx": "ky", "ky": "kx"}  # noqa: RUF012
    pairs = (("kx", "ky"),)

    def dofs(self, rotor):
        return (2 * self.node, rotor.plane_size + 2 * self.node)

    def _diag(self, x, y, rpm):
        at = jnp.asarray(0.0 if rpm is None else rpm, dtype=float)
        x, y = (jnp.broadcast_to(jnp.asarray(v, dtype=float), at.shape) for v in (x, y))
        return block(x, jnp.zeros_like(x), jnp.zeros_like(x), y)

    def stiffness(self, rpm=None, frequency=None):
        return self._diag(self.kx, self.ky, rpm)

    def damping(self, rpm=None, frequency=None):
        return self._diag(self.c, self.c, rpm)

    @property
    def is_damped(self):
        return not zero(self.c)

    @property
    def is_symmetric(self):
        return not self.is_damped

    @property
    def is_isotropic(self):
        return self.is_symmetric and same(self.kx, self.ky)

    def supported_nodes(self, axis, built):
        return (self.node,) if float(getattr(self, f"k{axis}")) > 0 else ()


@pytest.fixture(scope="module", autouse=True)
def mount_type():
    register_support(Mount)
    yield Mount
    unregister_support("mount")


def acww_dict():
    with open(EXAMPLES["acww1000"], "rb") as fh:
        return tomllib.load(fh)


def with_mount(kx=1.2e8, ky=0.8e8, c=0.0):
    """The ACWW 1000 with its lower bearing replaced by a mount (and the same rotor with the
    equivalent bearing)."""
    data = acww_dict()
    lower = next(b for b in data["bearing"] if b["name"] == "lower")
    data["bearing"] = [b for b in data["bearing"] if b["name"] != "lower"]
    mounted = dict(data, mount=[{"name": "m1", "at": lower["at"], "kx": kx, "ky": ky, "c": c}])
    bearing = dict(name="lower", at=lower["at"], kxx=kx, kyy=ky, cxx=c, cyy=c)
    return rj.rotor_from_dict(mounted), rj.rotor_from_dict(dict(data, bearing=[*data["bearing"], bearing]))


def test_registered_and_read_from_a_dict():
    assert support_type("mount") is Mount
    assert "mount" in rj.model.FIELDS and rj.model.field_of_path("mount.m1.kx").unit == "N/m"
    rotor, _ = with_mount()
    (m,) = rotor.supports_of("mount")
    assert isinstance(m, Mount) and m.name == "m1" and m.kx == 1.2e8 and m.c == 0.0
    assert rotor.bearing_names() == ["upper"] and rotor.supports[-1] is m
    assert rotor.structure == "hermitian"  # kx != ky, undamped
    assert with_mount(ky=1.2e8)[0].structure == "isotropic"
    assert with_mount(c=500.0)[0].structure == "general"


def test_read_from_a_toml_file(tmp_path):
    text = EXAMPLES["acww1000"].read_text().split("[[bearing]]")
    path = tmp_path / "mounted.toml"
    path.write_text(
        "[[bearing]]".join(text[:2]) + '\n[[mount]]\nname = "soft"\nat = 0.45\nkx = 3e7\nky = 3e7\n', encoding="utf-8"
    )
    rotor = rj.load_model(path)
    assert [m.name for m in rotor.supports_of("mount")] == ["soft"]
    assert rotor.supports_of("mount")[0].c == 0.0  # a field with a default may be left out
    assert rotor.structure == "isotropic"


@pytest.mark.parametrize("c", [0.0, 800.0])
def test_assembles_like_the_equivalent_bearing(c):
    rotor, ref = with_mount(c=c)
    for rpm in (None, 1500.0):
        a, b = rj.assemble(rotor, rpm), rj.assemble(ref, rpm)
        for name in ("M", "K", "C", "G"):
            A, B = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
            assert np.allclose(A, B, rtol=1e-12, atol=1e-12 * np.abs(B).max()), name
    assert np.abs(np.asarray(rj.assemble(rotor).C)).max() == c  # the mount is the only damper


def test_a_rotor_with_mounts_is_a_pytree():
    rotor, _ = with_mount(c=800.0)
    leaves = jax.tree_util.tree_leaves(rotor.supports_of("mount"))
    assert [float(x) for x in leaves] == [1.2e8, 0.8e8, 800.0]
    K = jax.jit(lambda r: rj.assemble(r, 1000.0).K)(rotor)
    np.testing.assert_array_equal(np.asarray(K), np.asarray(rj.assemble(rotor, 1000.0).K))
    doubled = jax.tree_util.tree_map(lambda x: 2 * x, rotor)
    assert doubled.supports_of("mount")[0].c == 1600.0 and doubled.structure == rotor.structure


def test_modes_like_the_equivalent_bearing():
    rotor, ref = with_mount()
    a, b = rj.modes(rotor, 3000.0, count=4), rj.modes(ref, 3000.0, count=4)
    np.testing.assert_allclose(np.asarray(a.frequency_hz), np.asarray(b.frequency_hz), rtol=1e-10)


def test_value_paths_get_set_and_gradient():
    rotor, _ = with_mount()
    paths = rj.value_paths(rotor)
    assert [p for p in paths if p.startswith("mount.")] == ["mount.m1.kx", "mount.m1.ky", "mount.m1.c"]
    assert rj.get_value(rotor, "mount.m1.ky") == 0.8e8
    stiff = rj.replace_values(rotor, {"mount.m1.kx": 2e8, "mount.m1.ky": 2e8})
    assert stiff.supports_of("mount")[0].kx == 2e8 and stiff.structure == "isotropic"
    assert rj.replace_values(rotor, {"mount.m1.c": 10.0}).structure == "general"
    with pytest.raises(rj.ModelError, match=r"unknown field 'kxx'; mount fields: kx, ky, c"):
        rj.get_value(rotor, "mount.m1.kxx")
    with pytest.raises(rj.ModelError, match=r"no mount 'm2'; mounts: m1"):
        rj.model.check_path(rotor, "mount.m2.kx")

    node = rotor.supports_of("mount")[0].node

    def kx_entry(k):  # the x-x stiffness at the mount's node, linked kx = ky (stays isotropic)
        r = rj.replace_values(rotor, {"mount.m1.kx": k, "mount.m1.ky": k})
        return rj.assemble(r).K[2 * node, 2 * node]

    k0 = float(rj.assemble(rotor).K[2 * node, 2 * node]) - 1.2e8
    assert float(jax.jit(kx_entry)(5e7)) == pytest.approx(k0 + 5e7, rel=1e-12)
    assert float(jax.grad(kx_entry)(5e7)) == pytest.approx(1.0, rel=1e-12)
    ks = jnp.array([1e7, 2e7, 3e7])
    np.testing.assert_allclose(np.asarray(jax.vmap(kx_entry)(ks)), k0 + np.asarray(ks), rtol=1e-12)


def test_identification_parameters_and_mirror():
    rotor, _ = with_mount()
    params = [rid.Parameter("mount.m1.kx", 1e6, 1e9), rid.Parameter("mount.m1.ky", 1e6, 1e9)]
    p = rid.parameterise(params, rotor)
    assert p.initial == (1.2e8, 0.8e8)
    moved = p.apply_values(rotor, jnp.array([3e8, 4e8]))
    assert (rj.get_value(moved, "mount.m1.kx"), rj.get_value(moved, "mount.m1.ky")) == (3e8, 4e8)
    np.testing.assert_array_equal(rid.mirror_permutation(p), [1, 0])
    # c mirrors to itself; a kx without its ky has no mirror image
    assert rid.mirror_permutation(rid.parameterise([rid.Parameter("mount.m1.c", 1.0, 1e4)], rotor)) is None
    assert rid.mirror_permutation(rid.parameterise(params[:1], rotor)) is None
    # mixed with a bearing: each type mirrors by its own map
    both = [*params, rid.Parameter("bearing.upper.kxx", 1e6, 1e9), rid.Parameter("bearing.upper.kyy", 1e6, 1e9)]
    np.testing.assert_array_equal(rid.mirror_permutation(rid.parameterise(both, rotor)), [1, 0, 3, 2])


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("kx", -1.0, r"^model\.mount\[0\]\.kx: must be >= 0 \(mount stiffness in x, N/m\), got -1\.0$"),
        ("c", "soft", r"^model\.mount\[0\]\.c: expected a number, got 'soft'$"),
        ("ky", float("inf"), r"^model\.mount\[0\]\.ky: must be finite, got inf$"),
        ("kz", 1.0, r"^model\.mount\[0\]: unknown key 'kz'"),
    ],
)
def test_bad_field_is_one_line_naming_it(key, value, message):
    data = acww_dict()
    data["mount"] = [{"name": "m1", "at": 0.45, "kx": 1e8, "ky": 1e8, key: value}]
    with pytest.raises(rj.ModelError, match=message) as info:
        rj.rotor_from_dict(data)
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


def test_a_mount_alone_does_not_hold_the_rotor():
    data = acww_dict()
    data["bearing"] = data["bearing"][:1]
    data["mount"] = [{"at": 0.45, "kx": 1e8, "ky": 0.0}]
    with pytest.raises(rj.ModelError, match=r"not supported in y .* found 1$"):
        rj.rotor_from_dict(data)
    data["mount"][0]["ky"] = 1e8
    assert rj.rotor_from_dict(data).supports_of("mount")[0].name == ""


def test_an_incomplete_type_fails_when_built_and_registry_checks():
    @pytree_dataclass
    class Half(SupportElement):  # no damping, no solver-path facts
        k: float
        table = "half"
        fields = (Field("k", "N/m", "stiffness", low=0.0),)

        def dofs(self, rotor):
            return (0, rotor.plane_size)

        def stiffness(self, rpm=None, frequency=None):
            return jnp.eye(2) * self.k

    with pytest.raises(TypeError, match="abstract"):
        Half(k=1.0)
    with pytest.raises(TypeError, match="already registered"):
        register_support(type("Mount", (Half,), {"table": "bearing"}))
    with pytest.raises(TypeError, match="'disk' is a model group"):
        register_support(type("Disky", (Half,), {"table": "disk"}))
    assert support_type("half") is None


def test_x_y_twin_is_a_symmetry_at_the_same_speed_and_covers_housings():
    """The twin `mirror` names (kxx <-> kyy, cxx <-> cyy on bearings and housings, mx <-> my, the
    cross terms kept) has the natural frequencies of the anisotropic, cross-coupled housing
    machine at 1000 rpm (measured 6e-13); the plain reflection that also swaps kxy <-> kyx is
    the machine at -1000 rpm (3.5e-3 off at +1000 rpm, 8e-13 at -1000 rpm); the bearings'
    housing's twin without mx <-> my is not one; identification's permutation maps a housing's
    fields."""
    from test_machines import model as machines_model

    tab = machines_model("housing")
    rotor = tab.replace(bearings=tuple(b.at_speed(1000.0) if b.rpm else b for b in tab.bearings))
    h = rotor.housings[0]
    assert rotor.bearings[0].kxy != -rotor.bearings[0].kyx or rotor.bearings[0].kxy != 0.0  # cross-coupled
    aniso = dataclasses.replace(h, kxx=2.0 * h.kxx, cyy=3.0 * h.cyy + 50.0, my=1.5 * h.my, kxy=0.1 * h.kxx)
    rotor = rotor.replace(housings=(aniso, *rotor.housings[1:]))
    cross = {"kxy": "kyx", "kyx": "kxy", "cxy": "cyx", "cyx": "cxy"}

    def mirrored(s, extra=None):
        m = {**type(s).mirror, **(extra or {})}
        return dataclasses.replace(s, **{f: getattr(s, g) for f, g in m.items()})

    def freqs(r, rpm=1000.0):
        return np.sort(np.asarray(rj.modes(r, rpm).frequency_hz))[:8]

    def both(r, extra=None):
        return r.replace(
            bearings=tuple(mirrored(b, extra) for b in r.bearings),
            housings=tuple(mirrored(x, extra) for x in r.housings),
        )

    f0 = freqs(rotor)
    np.testing.assert_allclose(freqs(both(rotor)), f0, rtol=1e-10)
    reflected = both(rotor, cross)
    assert np.max(np.abs(freqs(reflected) / f0 - 1.0)) > 1e-3
    np.testing.assert_allclose(freqs(reflected, -1000.0), f0, rtol=1e-10)
    # the housing's masses belong to its twin: without mx <-> my it is not one
    massless = rotor.replace(housings=tuple(mirrored(x, {"mx": "mx", "my": "my"}) for x in rotor.housings))
    assert np.max(np.abs(freqs(massless) / f0 - 1.0)) > 3e-4  # measured 7.1e-4
    name = h.name
    params = [rid.Parameter(f"housing.{name}.{f}", 1.0, 1e10) for f in ("kxx", "kyy", "mx", "my", "kxy")]
    np.testing.assert_array_equal(rid.mirror_permutation(rid.parameterise(params, rotor)), [1, 0, 3, 2, 4])
