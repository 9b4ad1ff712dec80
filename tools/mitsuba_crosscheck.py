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
A second render under the bundled sunset map compares image means only: both filter texels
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


def write_grid(path):
    n = 16
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    v = (2.0 + 1.5 * np.sin(x / 2.0) * np.cos(y / 3.0) + 0.5 * np.sin(z / 1.7)).clip(0) * 3.0
    mi.VolumeGrid(v.astype(np.float32)[..., np.newaxis]).write(path)


def mitsuba_render(vol, emitter, out):
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": 1000, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": FOV, "fov_axis": "x",
            "to_world": T().look_at(origin=ORIGIN, target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": SPP, "seed": 7},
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


def kiri_render(kiri, work, vol, light, out):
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
    mask = var.max(axis=2) > 1e-9  # pixels whose rays met the medium (background: rounding only)
    z = ((k - m) / np.sqrt(2 * var + 1e-12))[mask]
    tests = z.size
    alpha = 1 - (1 - 0.01) ** (1 / tests)
    z_crit = NormalDist().inv_cdf(1 - alpha / 2)
    background = ~mask
    bg_err = float(np.abs(k[background] - m[background]).max()) if background.any() else 0.0
    print(f"constant environment: {mask.sum()} medium pixels, {tests} z-tests; z mean {z.mean():.3f}, "
          f"std {z.std():.3f}, max |z| {np.abs(z).max():.2f} (critical {z_crit:.2f}); "
          f"image means kiri {k.mean():.5f} mitsuba {m.mean():.5f}; background max |diff| {bg_err:.2e}")
    # Background pixels: radiance 1 × colour in both; silhouette pixels whose Mitsuba samples
    # grazed the medium while Kiri's did not may differ by a little.
    failed = int(np.abs(z).max() > z_crit) + int(bg_err > 2e-3)

    sun = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "envmaps", "sunset.exr")
    m2 = mitsuba_render(vol, {"type": "envmap", "filename": sun}, os.path.join(work, "mitsuba-sunset.exr"))
    k2, _ = kiri_render(kiri, work, vol, f'type = "envmap"\npath = "{sun}"', os.path.join(work, "kiri-sunset.exr"))
    rel = abs(k2.mean() - m2.mean()) / m2.mean()
    print(f"sunset envmap (bilinear in both, texel positions half a texel apart): image means kiri {k2.mean():.5f} "
          f"mitsuba {m2.mean():.5f} ({100 * rel:.2f}% apart)")
    failed += int(rel > 0.01)
    print(f"mitsuba-crosscheck: {3 - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
