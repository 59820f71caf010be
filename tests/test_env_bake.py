"""The environment bake: every term against a dense texel sum, invariants, reproducibility, I/O."""

import numpy as np
import pytest

from addon.core import exr
from addon.core.env import bake, bright, convolve, equirect, kernels, prefilter

#: float32 FFT path vs float64 dense sum, relative to the mean (see test_env_convolve).
FFT_TOL = 2e-5
#: A small bake whose convolutions all read the full 32x64 source (source_factor 2, out 16).
SMALL = bake.EnvConfig(
    specular_levels=5,
    specular_tail=0.0,
    specular_heights=(16, 16, 16, 16),
    multiple_rough=(0.25, 1.0),
    multiple_height=16,
    diffuse_rough=(0.0, 1.0),
    diffuse_r=(0.0, 0.5),
    diffuse_height=16,
)


def _env(seed=0, h=32):
    rng = np.random.default_rng(seed)
    img = (rng.random((h, 2 * h, 3)) ** 4).astype(np.float32)
    img[5, 9] = [200.0, 150.0, 100.0]  # a small sun
    return img


def _rel(a, b):
    return float(np.abs(np.asarray(a, np.float64) - b).max() / np.abs(b).mean())


def test_every_term_matches_dense_sum():
    env = _env()
    b = bake.bake_environment(env, SMALL)
    assert np.array_equal(b.specular[0], env)
    assert b.specular_rough == [0.0, 0.25, 0.5, 0.75, 1.0]
    for img, rough in zip(b.specular[1:], b.specular_rough[1:], strict=True):
        ref = convolve.brute_force(env, 16, 32, kernels.ggx(rough**2))
        assert _rel(img, ref) < FFT_TOL
    for img, rough in zip(b.multiple, b.multiple_rough, strict=True):
        assert _rel(img, convolve.brute_force(env, 16, 32, kernels.multiple(rough))) < FFT_TOL
    for i, rough in enumerate(b.diffuse_rough):
        for j, r in enumerate(b.diffuse_r):
            ref = convolve.brute_force(env, 16, 32, kernels.diffuse(rough, r))
            assert _rel(b.diffuse[i][j], ref) < FFT_TOL


def test_default_layout_shapes():
    b = bake.bake_environment(_env(h=64))
    assert b.specular_rough == list(prefilter.DEFAULT_ROUGH) and len(b.specular) == 17
    # level heights: the default HEIGHTS capped at the 64-row working height
    assert [im.shape[0] for im in b.specular] == [64] * 8 + [32] * 9
    assert len(b.multiple) == 8 and b.multiple[0].shape == (32, 64, 3)
    assert len(b.diffuse) == 7 and all(len(row) == 4 for row in b.diffuse)  # rough 1/6 steps


def test_constant_environment_gives_constant_everywhere():
    env = np.full((32, 64, 3), [0.5, 2.0, 7.0], np.float32)
    b = bake.bake_environment(env)
    for _, _, _, img in b.images():
        assert np.allclose(img, env[0, 0], rtol=2e-5)


def test_rotation_about_z_rolls_every_term():
    env = _env(1)
    b0 = bake.bake_environment(env, SMALL)
    b1 = bake.bake_environment(np.roll(env, 6, axis=1), SMALL)  # 6 source columns = 3 output
    for (_, _, _, a), (_, _, _, c) in zip(b0.images(), b1.images(), strict=True):
        shift = 6 * a.shape[1] // env.shape[1]
        assert np.allclose(np.roll(a, shift, axis=1), c, rtol=1e-4, atol=1e-4 * a.mean())


def test_two_bakes_byte_identical(tmp_path):
    env = _env(2)
    m1 = bake.bake_environment(env, SMALL).write(str(tmp_path / "a"))
    m2 = bake.bake_environment(env, SMALL).write(str(tmp_path / "b"))
    assert m1 == m2
    for e in m1["images"]:
        assert (tmp_path / "a" / e["file"]).read_bytes() == (
            tmp_path / "b" / e["file"]
        ).read_bytes()


def test_write_load_roundtrip_and_manifest(tmp_path):
    path = str(tmp_path / "src.exr")
    exr.write_exr(path, _env(3))
    b = bake.bake_environment(path, SMALL)
    man = b.write(str(tmp_path / "out"))
    assert man["source"]["sha256"] == exr.file_sha256(path)
    assert man["layout"] == "equirect" and "atan2" in man["mapping"]
    assert man["bright_texels"]["count"] == 1  # _env's sun
    assert len(man["images"]) == 5 + 2 + 4
    back = bake.EnvBake.load(str(tmp_path / "out"))
    assert back.specular_rough == b.specular_rough and back.diffuse_r == b.diffuse_r
    for (_, _, _, a), (_, _, _, c) in zip(b.images(), back.images(), strict=True):
        assert np.array_equal(a, c)
    with pytest.raises(ValueError, match="manifest"):
        bake.EnvBake.load(str(tmp_path))


def test_bad_pixels_do_not_break_the_bake():
    env = _env(4)
    env[3, 3] = np.nan
    env[4, 4] = -np.inf
    with pytest.warns(UserWarning, match="bad components"):
        b = bake.bake_environment(env, SMALL)
    assert all(np.all(np.isfinite(img)) and img.min() >= 0 for *_, img in b.images())
    assert b.info["source"]["replaced"]["nan"] == 3


def test_bright_split_is_exact():
    env = _env(5)
    residual, lights = bright.split(env)
    assert lights.count >= 1
    back = residual.astype(np.float64)
    h, w = env.shape[:2]
    d = equirect.directions(h, w).reshape(-1, 3)
    om = equirect.solid_angles(h, w).reshape(-1)
    for direction, power in zip(lights.directions, lights.power, strict=True):
        idx = int(np.argmax(d @ direction))
        back.reshape(-1, 3)[idx] += power / om[idx]
    assert np.allclose(back, env, rtol=1e-6, atol=0)


@pytest.mark.parametrize("split", [True, False])
def test_single_bright_texel_gives_kernel_shape_with_coarse_sources(split):
    # split=False is the control: without point lights the coarse sources miss the bound.
    CONFIG = bake.EnvConfig() if split else bake.EnvConfig(bright_max=0)
    # Default layout on a 256x128 image: specular levels 4-8 and Q read a 128x64 source,
    # but the bright texel is a point light evaluated exactly. Only the residual share
    # of the texel, tau * Omega_b / (4 pi) of it, goes through the coarse grid.
    h = 128
    env = np.zeros((h, 2 * h, 3), np.float32)
    env[37, 151] = 500.0
    b = bake.bake_environment(env, CONFIG)
    share = bright.TAU * equirect.row_solid_angles(h, 2 * h)[37] / (4 * np.pi)
    assert share < 5e-3
    for name, kind, params, img in b.images():
        if (kind == "specular" and params["level"] < 4) or kind == "multiple":
            continue  # these read the full 256x128 image: nothing coarse to test
        if kind == "specular":
            k = kernels.ggx(params["rough"] ** 2)
        else:
            k = kernels.diffuse(params["rough"], params["r"])
        # Reference: the texel sum over the full image (zonal_convolve == brute_force, tested).
        ref = convolve.zonal_convolve(env, img.shape[0], img.shape[1], k)
        ok = np.abs(img - ref).max() <= 2 * share * ref.max() + 1e-6
        if split:
            assert ok, name
        elif not ok:
            return  # the control fails somewhere, as it must
    assert split, "without the split every term met the bound: the test cannot fail"


def test_bright_split_edge_cases():
    black = np.zeros((16, 32, 3), np.float32)
    res, lights = bright.split(black)
    assert lights.count == 0 and np.array_equal(res, black)
    env = _env(7)
    env[2:6, 2:6] = 1e4  # 16 equally bright texels
    _, few = bright.split(env, max_count=5)
    assert few.count == 5
    _, none = bright.split(env, max_count=0)
    assert none.count == 0
    # Ranked by excess power: the texels nearest the equator (largest solid angle) come first.
    _, all_ = bright.split(env)
    assert all_.count == 16  # _env's sun (200) is now below 64 x the raised mean
    z = np.abs(few.directions[:, 2])
    assert z.max() <= np.sort(np.abs(all_.directions[:, 2]))[5] + 1e-12


def test_bake_env_command_bakes_lights_and_light_free_copies(tmp_path, capsys):
    """`bake-env --lights N` bakes rung 5's environment: lights in the manifest and, unless
    --lights-free-rough off, the light-free copies; a bad value is a clear error (exit 2)."""
    from addon.cli import main as cli_main
    from addon.core import exr

    env = _env(h=64)
    env[20:24, 40:48] = 300.0  # a wide bright patch: a light kept in the sharp levels
    src = str(tmp_path / "env.exr")
    exr.write_exr(src, env)
    kinds = {}
    for free in ("0.4", "off"):
        out = str(tmp_path / f"out_{free}")
        args = ["bake-env", "--hdri", src, "--out", out, "--lights", "2"]
        assert cli_main([*args, "--lights-free-rough", free]) == 0
        back = bake.EnvBake.load(out)
        assert back.lights is not None
        kinds[free] = back.specular_free is not None
    assert kinds == {"0.4": True, "off": False}
    capsys.readouterr()
    bad = ["bake-env", "--hdri", src, "--out", str(tmp_path / "x"), "--lights", "-1"]
    assert cli_main(bad) == 2
    assert "--lights" in capsys.readouterr().err
