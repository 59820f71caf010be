"""The shipped tables (luts/): checksums, determinism, rebake agreement, independent accuracy."""

import json
import os

import numpy as np
import pytest
from conftest import TABLE_TOL

from addon.core import albedo, ef_basis, exr, fresnel, luts, reference
from addon.core import kulla_conty as kc

LUT_DIR = luts.default_lut_dir()


@pytest.fixture(scope="module")
def shipped():
    return luts.load_luts(LUT_DIR)


def test_manifest_describes_every_table(shipped):
    arrays, manifest = shipped
    assert manifest["generator"] == luts.GENERATOR
    assert manifest["generator_version"] == luts.GENERATOR_VERSION
    assert set(arrays) == {"ggx_E", "ggx_E_avg", "F_avg", "D0", "D0_avg", "edgetint_factor"}
    for name, entry in manifest["tables"].items():
        assert list(arrays[name].shape) == entry["shape"], name
        assert "x" in entry and "what" in entry, name
        assert np.all(np.isfinite(arrays[name])), name


def test_checksums_match_the_manifest(shipped):
    arrays, manifest = shipped
    for name, entry in manifest["tables"].items():
        assert exr.array_sha256(arrays[name]) == entry["sha256_data"], name
        assert exr.file_sha256(os.path.join(LUT_DIR, entry["file"])) == entry["sha256_file"], name


def test_two_bakes_are_byte_identical(tmp_path):
    cfg = luts.LutConfig(n_mu=8, n_rough=8, n_r=8, n_g=8, n_factor=9, n_u1=16, n_u2=8, n_avg=16)
    a = luts.bake_luts(tmp_path / "a", cfg)
    b = luts.bake_luts(tmp_path / "b", cfg)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    for entry in a["tables"].values():
        fa = (tmp_path / "a" / entry["file"]).read_bytes()
        assert fa == (tmp_path / "b" / entry["file"]).read_bytes()


def test_low_sample_rebake_agrees_with_the_shipped_tables(shipped):
    """48 x 24 quadrature nodes instead of 128 x 64: measured max difference 6.5e-4 (ggx_E)."""
    arrays, _ = shipped
    tables = luts.Baker(luts.LutConfig(n_u1=48, n_u2=24, n_avg=32)).all_tables()
    for name, (arr, _) in tables.items():
        np.testing.assert_allclose(arr, arrays[name], atol=TABLE_TOL, rtol=0, err_msg=name)


def cells_with_edges(n, rng, k=12):
    """Random interior cells plus every edge: mu = 0, mu = 1, rough = 0, rough = 1."""
    idx = [(i, j) for i in (0, n - 1) for j in range(0, n, 5)]
    idx += [(i, j) for j in (0, n - 1) for i in range(2, n - 1, 6)]
    idx += [tuple(x) for x in rng.integers(0, n, (k, 2))]
    return np.array(idx)


def ndf_rule(mu_index):
    # Near mu = 0 the NDF-space integrand is sharply peaked: a finer rule is needed there.
    return (1536, 768) if mu_index == 0 else (384, 192)


def test_E_against_an_independent_quadrature(shipped):
    arrays, _ = shipped
    e = arrays["ggx_E"][..., 0]
    n = e.shape[0]
    axis = luts.axis(n)
    for i, j in cells_with_edges(n, np.random.default_rng(1)):
        nu, nphi = ndf_rule(i)
        ref = reference.albedo_ndf_quadrature(axis[i], axis[j], n_u=nu, n_phi=nphi)[0]
        assert abs(e[j, i] - ref) <= TABLE_TOL, (axis[i], axis[j], e[j, i], ref)


def test_E_avg_against_an_independent_average(shipped):
    arrays, _ = shipped
    e_avg = arrays["ggx_E_avg"][0, :, 0]
    axis = luts.axis(e_avg.size)
    mu, w = albedo.gauss_legendre(40)
    for j in (0, 7, 16, 25, e_avg.size - 1):
        ref = np.sum(2 * w * mu * reference.albedo_ndf_quadrature(mu, np.full_like(mu, axis[j])))
        assert abs(e_avg[j] - ref) <= TABLE_TOL, (axis[j], e_avg[j], ref)


def test_F_avg_against_simpson(shipped):
    arrays, _ = shipped
    fa = arrays["F_avg"][..., 0]  # [y, r]: rows at the edge-tint coordinate
    ax_y, ax_r = luts.axis(fa.shape[0]), luts.axis(fa.shape[1])
    for jy in (0, 5, 17, fa.shape[0] - 1):
        for ir in (0, 9, 22, fa.shape[1] - 1):
            g = fresnel.tint_from_coordinate(ax_r[ir], ax_y[jy])
            assert abs(fa[jy, ir] - reference.f_avg_simpson(ax_r[ir], g)) <= TABLE_TOL


def hard_tints(n=4000, seed=4):
    """(r, g) over the whole square, half of them with 1 - g log-uniform in [1e-6, 1] (where
    measured metals' red channels sit: 1 - g ~ 1e-3), plus g = 1 exactly and the presets."""
    from addon.presets import load_presets

    rng = np.random.default_rng(seed)
    r = rng.uniform(0.0, 1.0, n)
    g = np.concatenate(
        [rng.uniform(0.0, 1.0, n // 2), 1.0 - 10.0 ** rng.uniform(-6, 0, n - n // 2)]
    )
    g[:50] = 1.0
    presets = load_presets().values()
    r = np.concatenate([r] + [np.asarray(p.reflectivity) for p in presets])
    g = np.concatenate([g] + [np.asarray(p.edgetint) for p in presets])
    return r, g


def test_F_avg_interpolates_to_1e_3_near_edgetint_1(shipped):
    """Bilinear F_avg at (r, tint_coordinate(r, g)) is within 1e-3 of the exact F_avg everywhere,
    next to g = 1 too. Along g itself a 32 x 32 table errs by up to 1.0e-2 there (F_avg jumps
    within 1 - g ~ (1 - r)^2 of g = 1), which (1 - E) F_ms amplifies (1 + E_avg) / E_avg times:
    1.6 % relative L2 for copper at rough 1 (docs/tables.md)."""
    arrays, _ = shipped
    r, g = hard_tints()
    exact = albedo.f_avg(r, g)
    got = ef_basis.bilinear_nodes(arrays["F_avg"], r, fresnel.tint_coordinate(r, g))[:, 0]
    print(f"F_avg bilinear max error: at (r, y) {np.abs(got - exact).max():.2e}", end="")
    assert np.abs(got - exact).max() < 1e-3
    # The same table size along g itself: the error this coordinate removes.
    ax = luts.axis(arrays["F_avg"].shape[0])
    rr, gg = np.meshgrid(ax, ax, indexing="xy")
    along_g = ef_basis.bilinear_nodes(albedo.f_avg(rr, gg)[..., None], r, g)[:, 0]
    print(f", along g {np.abs(along_g - exact).max():.2e}")
    assert np.abs(along_g - exact).max() > 5e-3


def test_the_edge_tint_coordinate_is_monotone_and_inverts(shipped):
    r, g = hard_tints(seed=5)
    y = fresnel.tint_coordinate(r, g)
    assert np.all((y >= 0) & (y <= 1))
    np.testing.assert_allclose(fresnel.tint_from_coordinate(r, y), g, atol=1e-9)
    gs = np.linspace(0, 1, 101)
    for rv in (1e-8, 0.04, 0.5, 0.95, 1.0):
        ys = fresnel.tint_coordinate(np.full_like(gs, rv), gs)
        assert np.all(np.diff(ys) >= 0) and ys[0] == 0.0 and abs(ys[-1] - 1.0) < 1e-12, rv
    assert fresnel.tint_coordinate(0.0, 0.3) == 0.3  # empty range: y = g


def test_D0_against_an_independent_quadrature(shipped):
    arrays, _ = shipped
    d0 = arrays["D0"][..., 0]
    e_avg = arrays["ggx_E_avg"][0, :, 0]
    n = d0.shape[0]
    n_mu = d0.shape[1] // n
    axis = luts.axis(n)
    rng = np.random.default_rng(2)
    for i, j in cells_with_edges(n, rng, k=8):
        k = int(rng.integers(0, n))
        for kr in (k, n - 1) if i == 0 else (k,):
            nu, nphi = ndf_rule(i)
            mu, ro, r = axis[i : i + 1], axis[j : j + 1], axis[kr : kr + 1]
            e = reference.albedo_ndf_quadrature(mu, ro, n_u=nu, n_phi=nphi)
            e_f = reference.albedo_ndf_quadrature(mu, ro, r, np.zeros(1), n_u=nu, n_phi=nphi)
            f_ms = kc.fms_factor(reference.f_avg_simpson(r[0], 0.0), e_avg[j])
            ref = kc.specular_albedo(e_f, e, f_ms)[0]
            got = d0[j, kr * n_mu + i]
            assert abs(got - ref) <= TABLE_TOL, (axis[i], axis[j], axis[kr], got, ref)


def test_D0_avg_is_the_average_of_D0(shipped):
    """Consistency of the two tables: 2 int D0 mu dmu by Simpson over the table's own mu nodes
    (32 nodes, so the rule itself carries up to ~2e-3 error where D0 is steep near mu = 0)."""
    arrays, _ = shipped
    d0 = arrays["D0"][..., 0]
    d0_avg = arrays["D0_avg"][..., 0]
    n = d0.shape[0]
    n_mu = d0.shape[1] // n
    mu = luts.axis(n_mu)
    per_r = d0.reshape(n, n, n_mu)  # [rough, r, mu]
    f = per_r * mu  # trapezoid rule by hand (np.trapz vs np.trapezoid differ across numpy 1/2)
    trap = 2 * np.sum(0.5 * (f[..., 1:] + f[..., :-1]) * np.diff(mu), axis=-1)
    np.testing.assert_allclose(trap, d0_avg, atol=5e-3)


def test_rough_zero_row_is_the_mirror_limit(shipped):
    """rough = 0: E = 1 and D0 = F(mu; r, 0) (every quadrature node has h = n). D0 carries the
    piecewise-linear interpolation of F between the cosine nodes: measured <= 5.1e-5."""
    arrays, _ = shipped
    np.testing.assert_allclose(arrays["ggx_E"][0, :, 0], 1.0, atol=1e-6)
    n = arrays["D0"].shape[0]
    n_mu = arrays["D0"].shape[1] // n
    mu = np.maximum(luts.axis(n_mu), 1e-6)
    r = luts.axis(n)
    expect = albedo.FRESNEL_MODELS["artistic"](mu[None, :], r[:, None], 0.0).ravel()
    np.testing.assert_allclose(arrays["D0"][0, :, 0], expect, atol=1e-4)
