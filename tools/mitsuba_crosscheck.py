"""Cross-check Kiri against Mitsuba 3 on a scene both can render: an exponential heterogeneous
medium from a .vol grid (written by Mitsuba) in a box, trilinear lookup, albedo 0.8, isotropic
phase, under a constant environment, seen by a look-at pinhole camera with a horizontal field of
view. It checks, pixel by pixel, that the two renderers agree — which exercises the conventions
Kiri documents as Mitsuba's: cell-centred voxels with clamped trilinear lookup, the .vol layout
and ignored bounding box, the camera's orientation and fov axis, box pixel filter, and
extinction in 1/scene-units.

    pip install mitsuba==3.9.1 numpy
    python3 tools/mitsuba_crosscheck.py target/release/kiri [work-dir]

Per-pixel, per-channel z = (kiri − mitsuba) / sqrt(2 var_kiri) (both estimates have about the
same variance at equal spp), over the pixels that see the medium; the check fails if any |z|
exceeds the Šidák-corrected two-sided critical value for a family-wise false-alarm rate of 1%.
A chromatic medium (each channel's extinction a different multiple of the grid, ten times
apart; Kiri reads the one-channel grid with `scale = [r, g, b]`) is checked the same way, pixel
by pixel, against channel c of Mitsuba's render of the grey medium at channel c's scale, one
render per channel: the exact reference. Mitsuba's own chromatic estimator (`volpathmis`, on a
three-channel grid) is compared too and printed, not counted: its thinnest channel's estimate is
heavy-tailed, so at this spp its per-pixel means fall short where its rare bright samples have
not arrived (Kiri's one-sample MIS weights are bounded by 3).
A render under the bundled sunset map compares image means only: both filter texels
bilinearly, but Mitsuba places texel x at u = x/W (and row y at v = y/(H−1)), Kiri at the
texel's centre (x + ½)/W, so the two skies are shifted by half a texel.
"""
import os
import subprocess
import sys
import tempfile
from statistics import NormalDist

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
T = mi.ScalarTransform4f

WIDTH, HEIGHT, SPP = 48, 40, 2048
BOX_MIN, BOX_MAX = np.array([-0.5, -0.4, -0.6]), np.array([0.5, 0.4, 0.6])
ORIGIN, FOV = [0.6, 0.5, 3.0], 40.0


CHROMATIC = [1.0, 0.35, 0.1]


def write_grid(path, channels=(1.0,)):
    n = 16
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    v = (2.0 + 1.5 * np.sin(x / 2.0) * np.cos(y / 3.0) + 0.5 * np.sin(z / 1.7)).clip(0) * 3.0
    mi.VolumeGrid((v[..., np.newaxis] * np.array(channels)).astype(np.float32)).write(path)


def mitsuba_render(vol, emitter, out, integrator="volpath", seed=7, spp=SPP):
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 1000, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": FOV, "fov_axis": "x",
            "to_world": T().look_at(origin=ORIGIN, target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        },
        "emitter": emitter,
        "cube": {
            "type": "cube", "bsdf": {"type": "null"},
            "to_world": T().translate(((BOX_MIN + BOX_MAX) / 2).tolist()).scale(((BOX_MAX - BOX_MIN) / 2).tolist()),
            "interior": {
                "type": "heterogeneous", "albedo": 0.8, "scale": 1.0,
                "sigma_t": {"type": "gridvolume", "filename": vol, "filter_type": "trilinear",
                            "use_grid_bbox": False,
                            "to_world": T().translate(BOX_MIN.tolist()).scale((BOX_MAX - BOX_MIN).tolist())},
            },
        },
    })
    img = np.array(mi.render(scene))[..., :3]
    mi.Bitmap(img).write(out)
    return img


def kiri_render(kiri, work, vol, light, out, scale=1.0):
    scene = f"""
[render]
spp = {SPP}
russian_roulette = false
output = "{out}"
[camera]
type = "perspective"
origin = {ORIGIN}
target = [0.0, 0.0, 0.0]
fov = {FOV}
width = {WIDTH}
height = {HEIGHT}
[medium]
box_min = {BOX_MIN.tolist()}
box_max = {BOX_MAX.tolist()}
albedo = 0.8
scale = {scale}
[medium.density]
type = "vol"
path = "{vol}"
[medium.model]
type = "exponential"
[light]
{light}
"""
    path = os.path.join(work, "kiri-" + os.path.basename(out) + ".toml")
    with open(path, "w") as f:
        f.write(scene)
    subprocess.run([kiri, "render", path, "--variance", "--quiet"], check=True, stdout=subprocess.DEVNULL)
    read = lambda p: np.array(mi.Bitmap(p))[..., :3]
    return read(out), read(out[:-4] + ".variance.exr")


def compare(name, k, var, m, m_var=None):
    """Per-pixel, per-channel z-tests of Kiri's image `k` (per-pixel variance `var`) against
    Mitsuba's `m`, whose per-pixel variance is `m_var` (None: Kiri's, both estimators having
    about the same noise at equal spp); prints them and returns the number of failed checks."""
    mask = var.max(axis=2) > 1e-9  # pixels whose rays met the medium (background: rounding only)
    z = ((k - m) / np.sqrt(var + (var if m_var is None else m_var) + 1e-12))[mask]
    tests = z.size
    alpha = 1 - (1 - 0.01) ** (1 / tests)
    z_crit = NormalDist().inv_cdf(1 - alpha / 2)
    background = ~mask
    bg_err = float(np.abs(k[background] - m[background]).max()) if background.any() else 0.0
    print(f"{name}: {mask.sum()} medium pixels, {tests} z-tests; z mean {z.mean():.3f}, "
          f"std {z.std():.3f}, max |z| {np.abs(z).max():.2f} (critical {z_crit:.2f}); "
          f"image means kiri {k.mean():.5f} mitsuba {m.mean():.5f}; background max |diff| {bg_err:.2e}")
    # Background pixels: radiance 1 × colour in both; silhouette pixels whose Mitsuba samples
    # grazed the medium while Kiri's did not may differ by a little.
    return int(np.abs(z).max() > z_crit) + int(bg_err > 2e-3)


def main():
    kiri = os.path.abspath(sys.argv[1])
    work = os.path.abspath(sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="kiri-mitsuba-"))
    os.makedirs(work, exist_ok=True)
    vol = os.path.join(work, "grid.vol")
    write_grid(vol)

    radiance = [1.0, 0.8, 0.6]
    m = mitsuba_render(vol, {"type": "constant", "radiance": {"type": "rgb", "value": radiance}},
                       os.path.join(work, "mitsuba-constant.exr"))
    k, var = kiri_render(kiri, work, vol, f'type = "constant"\nradiance = {radiance}',
                         os.path.join(work, "kiri-constant.exr"))
    failed = compare("constant environment", k, var, m)

    vol_rgb = os.path.join(work, "grid-rgb.vol")
    write_grid(vol_rgb, CHROMATIC)
    sky = {"type": "constant", "radiance": {"type": "rgb", "value": radiance}}
    k, var = kiri_render(kiri, work, vol, f'type = "constant"\nradiance = {radiance}',
                         os.path.join(work, "kiri-chromatic.exr"), scale=CHROMATIC)
    # The exact reference: channel c of a grey medium at channel c's scale, one Mitsuba render
    # per channel.
    grey = np.empty_like(k)
    for c, scale in enumerate(CHROMATIC):
        vol_c = os.path.join(work, f"grid-{c}.vol")
        write_grid(vol_c, (scale,))
        grey[..., c] = mitsuba_render(vol_c, sky, os.path.join(work, f"mitsuba-grey-{c}.exr"))[..., c]
    failed += compare(f"chromatic extinction {CHROMATIC} against Mitsuba's grey media, one per channel", k, var, grey)
    # Mitsuba's own chromatic estimator, for the record (not a pass criterion): its estimate of
    # the thinnest channel is heavy-tailed (rare, bright samples), so it renders in 32
    # independent parts whose spread gives each pixel's standard error.
    parts = np.stack([mitsuba_render(vol_rgb, sky, os.path.join(work, "mitsuba-chromatic.exr"), "volpathmis",
                                     100 + s, SPP // 32) for s in range(32)])
    m, m_var = parts.mean(axis=0), parts.var(axis=0, ddof=1) / len(parts)
    mask = var.max(axis=2) > 1e-9
    print(f"chromatic: per-sample variance Mitsuba volpathmis / Kiri per channel "
          f"{[round(float(m_var[..., c][mask].mean() / var[..., c][mask].mean()), 2) for c in range(3)]}")
    compare(f"(for the record) chromatic extinction {CHROMATIC} against Mitsuba's volpathmis", k, var, m, m_var=m_var)

    sun = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "envmaps", "sunset.exr")
    m2 = mitsuba_render(vol, {"type": "envmap", "filename": sun}, os.path.join(work, "mitsuba-sunset.exr"))
    k2, _ = kiri_render(kiri, work, vol, f'type = "envmap"\npath = "{sun}"', os.path.join(work, "kiri-sunset.exr"))
    rel = abs(k2.mean() - m2.mean()) / m2.mean()
    print(f"sunset envmap (bilinear in both, texel positions half a texel apart): image means kiri {k2.mean():.5f} "
          f"mitsuba {m2.mean():.5f} ({100 * rel:.2f}% apart)")
    failed += int(rel > 0.01)
    print(f"mitsuba-crosscheck: {5 - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
