"""Per-sample noise of Kiri against Mitsuba 3 on the same exponential scene.

Both renderers draw the same picture: a 64³ octave-noise grid written as a Mitsuba .vol file,
τ = K·p^E with p ∈ [0, 1], in a box under a constant environment of radiance 1, exponential
(classic) medium with albedo 0.8 and an isotropic phase function, seen by the same look-at
pinhole camera with a box pixel filter. Mitsuba runs `volpath` (max_depth 1000, rr_depth 1000:
no roulette on the throughput, a global majorant), Kiri runs `volpath` with
`russian_roulette = false` and `max_depth = 1000`.

Each renderer renders the image `--seeds` times with independent seeds at `--spp` samples per
pixel. The per-pixel variance of the pixel estimate at that spp is the sample variance across
seeds; its mean over pixels and channels is compared as the ratio Kiri / Mitsuba, with a 95%
confidence interval from a jackknife over the seeds of each renderer (the two renderers are
independent, so the errors of the log-ratio add in quadrature). Precision grows with pixels ×
seeds; the spp of one seed only needs to be large enough for the seed means to be well behaved.
The image means of the two are compared as a sanity check (both are unbiased, so they must
agree within their noise).

    pip install mitsuba==3.9.1 numpy
    cargo build --release
    python3 tools/variance_vs_mitsuba.py target/release/kiri --E 2 --K 10
    python3 tools/variance_vs_mitsuba.py target/release/kiri --E 10 --K 10 --kiri-flag=--majorant=global

Mitsuba's renders are cached in the work directory (`--work`, default a folder under the
system's temporary directory named after the scene parameters), so experiments that change
only Kiri re-run only Kiri. `--kiri-flag` passes extra flags to `kiri render` (repeatable).
"""
import argparse
import hashlib
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

BOX_MIN, BOX_MAX = np.array([-0.5, -0.4, -0.6]), np.array([0.5, 0.4, 0.6])
ORIGIN, FOV = [0.6, 0.5, 3.0], 40.0
ALBEDO = 0.8


def noise_grid(n, octaves, seed):
    """Octave value noise on an n³ grid, normalized to [0, 1]: octave o is a random lattice of
    4·2^o points per side, trilinearly interpolated (periodic), with amplitude 2^−o."""
    rng = np.random.default_rng(seed)
    total = np.zeros((n, n, n))
    for o in range(octaves):
        f = 4 * 2**o
        lattice = rng.random((f, f, f))
        x = np.arange(n) * f / n
        i0 = np.floor(x).astype(int)
        w = x - i0
        i0, i1 = i0 % f, (i0 + 1) % f
        # Trilinear interpolation, one axis at a time.
        a = lattice[i0] * (1 - w)[:, None, None] + lattice[i1] * w[:, None, None]
        a = a[:, i0] * (1 - w)[None, :, None] + a[:, i1] * w[None, :, None]
        a = a[:, :, i0] * (1 - w)[None, None, :] + a[:, :, i1] * w[None, None, :]
        total += a * 0.5**o
    return (total - total.min()) / (total.max() - total.min())


def write_vol(path, tau):
    """A float32 single-channel Mitsuba .vol file; `tau` is indexed [z, y, x] (x fastest)."""
    nz, ny, nx = tau.shape
    header = b"VOL" + bytes([3]) + np.array([1, nx, ny, nz, 1], "<i4").tobytes()
    header += np.array([*BOX_MIN, *BOX_MAX], "<f4").tobytes()
    with open(path, "wb") as f:
        f.write(header + tau.astype("<f4").tobytes())


def mitsuba_renders(vol, width, height, spp, seeds):
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    T = mi.ScalarTransform4f
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": 1000, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": FOV, "fov_axis": "x",
            "to_world": T().look_at(origin=ORIGIN, target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "emitter": {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
        "cube": {
            "type": "cube", "bsdf": {"type": "null"},
            "to_world": T().translate(((BOX_MIN + BOX_MAX) / 2).tolist()).scale(((BOX_MAX - BOX_MIN) / 2).tolist()),
            "interior": {
                "type": "heterogeneous", "albedo": ALBEDO, "scale": 1.0,
                "sigma_t": {"type": "gridvolume", "filename": vol, "filter_type": "trilinear",
                            "use_grid_bbox": False,
                            "to_world": T().translate(BOX_MIN.tolist()).scale((BOX_MAX - BOX_MIN).tolist())},
            },
        },
    })
    return np.stack([np.array(mi.render(scene, seed=1000 + s, spp=spp))[..., :3] for s in range(seeds)])


def kiri_renders(kiri, work, vol, width, height, spp, seeds, flags):
    import mitsuba as mi  # only its EXR reader

    scene = f"""
[render]
spp = {spp}
russian_roulette = false
max_depth = 1000
[camera]
type = "perspective"
origin = {ORIGIN}
target = [0.0, 0.0, 0.0]
fov = {FOV}
width = {width}
height = {height}
[medium]
box_min = {BOX_MIN.tolist()}
box_max = {BOX_MAX.tolist()}
albedo = {ALBEDO}
[medium.density]
type = "vol"
path = "{os.path.basename(vol)}"
[medium.model]
type = "exponential"
[light]
type = "constant"
radiance = 1.0
"""
    path = os.path.join(work, "kiri.toml")
    with open(path, "w") as f:
        f.write(scene)
    out = os.path.join(work, "kiri-seed.exr")
    images = []
    for s in range(seeds):
        subprocess.run([kiri, "render", path, "--quiet", "--seed", str(1000 + s), "-o", out, *flags],
                       check=True, capture_output=True)
        images.append(np.array(mi.Bitmap(out))[..., :3])
    return np.stack(images)


def variance_with_error(images):
    """Mean over pixels and channels of the across-seed variance of the pixel estimate, and its
    jackknife standard error over the seeds."""
    b = images.shape[0]
    x = images.reshape(b, -1).astype(np.float64)
    v = x.var(axis=0, ddof=1).mean()
    # Leave-one-seed-out variances from the running sums.
    s1, s2 = x.sum(axis=0), (x * x).sum(axis=0)
    loo = [(((s2 - x[i] ** 2) - (s1 - x[i]) ** 2 / (b - 1)) / (b - 2)).mean() for i in range(b)]
    loo = np.array(loo)
    se = math.sqrt((b - 1) / b * ((loo - loo.mean()) ** 2).sum())
    return v, se


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("kiri", help="the kiri binary")
    ap.add_argument("--E", type=float, default=2.0, help="contrast exponent E of τ = K·p^E")
    ap.add_argument("--K", type=float, default=10.0, help="density K of τ = K·p^E (1/scene-unit)")
    ap.add_argument("--res", default="32x24", help="image size WxH")
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of each seed")
    ap.add_argument("--seeds", type=int, default=64, help="independent renders per renderer")
    ap.add_argument("--grid-seed", type=int, default=1, help="seed of the noise grid")
    ap.add_argument("--kiri-flag", action="append", default=[], help="extra flag for kiri render")
    ap.add_argument("--work", help="work directory (keeps the grid and Mitsuba's renders)")
    args = ap.parse_args()

    width, height = map(int, args.res.split("x"))
    key = f"E{args.E:g}-K{args.K:g}-g{args.grid_seed}-{width}x{height}-{args.spp}spp-{args.seeds}seeds"
    work = os.path.abspath(args.work or os.path.join(tempfile.gettempdir(), "kiri-variance-" + key))
    os.makedirs(work, exist_ok=True)

    vol = os.path.join(work, "grid.vol")
    tau = args.K * noise_grid(64, 6, args.grid_seed) ** args.E
    write_vol(vol, tau)
    print(f"grid: 64³, τ = {args.K:g}·p^{args.E:g}, mean τ {tau.mean():.3f}, max {tau.max():.3f}")

    digest = hashlib.sha256(open(vol, "rb").read()).hexdigest()[:16]
    cache = os.path.join(work, f"mitsuba-{digest}.npy")
    if os.path.exists(cache):
        m = np.load(cache)
    else:
        m = mitsuba_renders(vol, width, height, args.spp, args.seeds)
        np.save(cache, m)
    k = kiri_renders(os.path.abspath(args.kiri), work, vol, width, height, args.spp, args.seeds, args.kiri_flag)

    vk, sk = variance_with_error(k)
    vm, sm = variance_with_error(m)
    ratio = vk / vm
    se_log = math.hypot(sk / vk, sm / vm)
    lo, hi = ratio * math.exp(-1.96 * se_log), ratio * math.exp(1.96 * se_log)
    mk, mm = k.mean(), m.mean()
    pixels = width * height  # the channels are equal (grey medium, grey sky): one value per pixel
    z = (mk - mm) / math.sqrt((vk / k.shape[0] + vm / m.shape[0]) / pixels)
    flags = " ".join(args.kiri_flag) or "(none)"
    print(f"E = {args.E:g}, K = {args.K:g}, {width}x{height}, {args.spp} spp x {args.seeds} seeds; kiri flags {flags}")
    print(f"  mean per-pixel variance of the {args.spp}-spp estimate: kiri {vk:.4e} ± {sk:.1e}, "
          f"mitsuba {vm:.4e} ± {sm:.1e}")
    print(f"  ratio kiri/mitsuba {ratio:.3f}  (95% CI {lo:.3f} – {hi:.3f})")
    print(f"  image means: kiri {mk:.5f}, mitsuba {mm:.5f} (z of the difference, pixel-averaged: {z:.2f})")


if __name__ == "__main__":
    sys.exit(main())
