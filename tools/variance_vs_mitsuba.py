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

A chromatic medium (`--chromatic R,G,B`: each channel's τ is that factor times the grid's)
compares Kiri's hero-channel spectral MIS against Mitsuba's `volpath` (one channel samples each
path's distances) or, with `--mitsuba-integrator volpathmis`, Mitsuba's spectral MIS. Kiri reads
the one-channel grid with `scale = [R, G, B]`; Mitsuba reads a three-channel grid. With
`--chromatic`, Kiri also renders the grey medium at the largest channel's scale (the same
majorant, so the same tentative collisions) and at each channel's scale, and the cost of colour
is reported as ratios of samples/s (Kiri's own, over its render loop), measured alternately in
this process.

    python3 tools/variance_vs_mitsuba.py target/release/kiri --E 2 --K 10 --chromatic 1,0.35,0.1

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
import time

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
    """A float32 Mitsuba .vol file; `tau` is indexed [z, y, x] (x fastest), with a trailing
    channel axis for more than one channel."""
    if tau.ndim == 3:
        tau = tau[..., np.newaxis]
    nz, ny, nx, channels = tau.shape
    header = b"VOL" + bytes([3]) + np.array([1, nx, ny, nz, channels], "<i4").tobytes()
    header += np.array([*BOX_MIN, *BOX_MAX], "<f4").tobytes()
    with open(path, "wb") as f:
        f.write(header + tau.astype("<f4").tobytes())


def mitsuba_renders(vol, width, height, spp, seeds, integrator):
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    T = mi.ScalarTransform4f
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 1000, "rr_depth": 1000},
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
    images = [np.array(mi.render(scene, seed=1000 + s, spp=spp))[..., :3] for s in range(seeds)]
    return (np.stack(images) if images else None), scene


def mitsuba_samples_per_second(scene, width, height, spp):
    import mitsuba as mi

    start = time.perf_counter()
    mi.render(scene, seed=7, spp=spp)
    return width * height * spp / (time.perf_counter() - start)


def kiri_samples_per_second(kiri, path, spp, flags):
    """Kiri's own paths/s over its render loop (scene loading and structure building excluded)."""
    out = subprocess.run([kiri, "render", path, "--spp", str(spp), "-o", path[:-5] + "-timing.exr", *flags],
                         check=True, capture_output=True, text=True).stdout
    return float(out.split("paths/s=")[1].split()[0])


def kiri_scene(vol, width, height, spp, scale):
    return f"""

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
scale = {scale}
[medium.density]
type = "vol"
path = "{os.path.basename(vol)}"
[medium.model]
type = "exponential"
[light]
type = "constant"
radiance = 1.0
"""


def kiri_renders(kiri, work, scenes, seeds, flags):
    """Renders each scene text of `scenes` `seeds` times; returns the images and the scene files."""
    import mitsuba as mi  # only its EXR reader

    paths = []
    for i, text in enumerate(scenes):
        paths.append(os.path.join(work, f"kiri-{i}.toml"))
        with open(paths[-1], "w") as f:
            f.write(text)
    out = os.path.join(work, "kiri-seed.exr")
    images = [[] for _ in scenes]
    for s in range(seeds):
        for i, path in enumerate(paths):
            subprocess.run([kiri, "render", path, "--quiet", "--seed", str(1000 + s), "-o", out, *flags],
                           check=True, capture_output=True)
            images[i].append(np.array(mi.Bitmap(out))[..., :3])
    return [np.stack(im) for im in images], paths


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
    ap.add_argument("--chromatic", help="R,G,B: each channel's τ is that factor times the grid's")
    ap.add_argument("--mitsuba-integrator", default="volpath", choices=["volpath", "volpathmis"])
    ap.add_argument("--time-spp", type=int, default=256, help="spp of each timing render")
    ap.add_argument("--time-rounds", type=int, default=3, help="alternating timing rounds (median quoted)")
    ap.add_argument("--work", help="work directory (keeps the grid and Mitsuba's renders)")
    args = ap.parse_args()

    width, height = map(int, args.res.split("x"))
    rgb = [float(c) for c in args.chromatic.split(",")] if args.chromatic else None
    key = f"E{args.E:g}-K{args.K:g}-g{args.grid_seed}-{width}x{height}-{args.spp}spp-{args.seeds}seeds"
    if rgb:
        key += "-rgb" + "_".join(f"{c:g}" for c in rgb)
    work = os.path.abspath(args.work or os.path.join(tempfile.gettempdir(), "kiri-variance-" + key))
    os.makedirs(work, exist_ok=True)

    vol = os.path.join(work, "grid.vol")
    tau = args.K * noise_grid(64, 6, args.grid_seed) ** args.E
    write_vol(vol, tau)
    print(f"grid: 64³, τ = {args.K:g}·p^{args.E:g}, mean τ {tau.mean():.3f}, max {tau.max():.3f}")

    mitsuba_vol = vol
    if rgb:
        mitsuba_vol = os.path.join(work, "grid-rgb.vol")
        write_vol(mitsuba_vol, tau[..., np.newaxis] * np.array(rgb))
    digest = hashlib.sha256(open(mitsuba_vol, "rb").read()).hexdigest()[:16]
    cache = os.path.join(work, f"mitsuba-{args.mitsuba_integrator}-{digest}.npy")
    m, m_scene = mitsuba_renders(mitsuba_vol, width, height, args.spp, 0 if os.path.exists(cache) else args.seeds,
                                 args.mitsuba_integrator)
    if os.path.exists(cache):
        m = np.load(cache)
    else:
        np.save(cache, m)
    scenes = [kiri_scene(vol, width, height, args.spp, rgb if rgb else 1.0)]
    kiri = os.path.abspath(args.kiri)
    images, paths = kiri_renders(kiri, work, scenes, args.seeds, args.kiri_flag)
    k = images[0]
    if rgb:
        # For the speed only: grey media at the largest channel's scale and at each channel's.
        for i, scale in enumerate([max(rgb), *rgb]):
            paths.append(os.path.join(work, f"kiri-grey-{i}.toml"))
            with open(paths[-1], "w") as f:
                f.write(kiri_scene(vol, width, height, args.spp, scale))
    # Speed, measured side by side: the renders alternate round by round; medians are quoted.
    rates = [[] for _ in range(len(paths) + 1)]
    for _ in range(args.time_rounds):
        for i, path in enumerate(paths):
            rates[i].append(kiri_samples_per_second(kiri, path, args.time_spp, args.kiri_flag))
        rates[-1].append(mitsuba_samples_per_second(m_scene, width, height, args.time_spp))
    rate = [float(np.median(r)) for r in rates]

    vk, sk = variance_with_error(k)
    vm, sm = variance_with_error(m)
    ratio = vk / vm
    se_log = math.hypot(sk / vk, sm / vm)
    lo, hi = ratio * math.exp(-1.96 * se_log), ratio * math.exp(1.96 * se_log)
    mk, mm = k.mean(), m.mean()
    # Grey: the channels are equal (grey medium, grey sky), one value per pixel.
    pixels = width * height * (3 if rgb else 1)
    z = (mk - mm) / math.sqrt((vk / k.shape[0] + vm / m.shape[0]) / pixels)
    flags = " ".join(args.kiri_flag) or "(none)"
    print(f"E = {args.E:g}, K = {args.K:g}, {width}x{height}, {args.spp} spp x {args.seeds} seeds; kiri flags {flags}")
    print(f"  mean per-pixel variance of the {args.spp}-spp estimate: kiri {vk:.4e} ± {sk:.1e}, "
          f"mitsuba {vm:.4e} ± {sm:.1e}")
    print(f"  ratio kiri/mitsuba {ratio:.3f}  (95% CI {lo:.3f} – {hi:.3f})")
    print(f"  image means: kiri {mk:.5f}, mitsuba {mm:.5f} (z of the difference, pixel-averaged: {z:.2f})")
    print(f"  samples/s ({args.time_spp} spp, median of {args.time_rounds} alternating rounds): kiri {rate[0]:.0f}, "
          f"mitsuba {args.mitsuba_integrator} {rate[-1]:.0f} (ratio {rate[0] / rate[-1]:.2f})")
    print(f"  efficiency 1/(variance·time) kiri/mitsuba: {(vm / vk) * (rate[0] / rate[-1]):.2f}")
    if rgb:
        for c in range(3):
            vc = k[..., c].reshape(k.shape[0], -1).var(axis=0, ddof=1).mean()
            vmc = m[..., c].reshape(m.shape[0], -1).var(axis=0, ddof=1).mean()
            print(f"  channel {c} (τ × {rgb[c]:g}): variance kiri/mitsuba {vc / vmc:.3f}")
        per_channel = 3 / sum(1 / r for r in rate[2:5])  # three grey renders' samples/s, harmonic mean
        print(f"  colour's cost in time per sample, chromatic / grey: {rate[1] / rate[0]:.3f} against the grey "
              f"medium at the largest channel's scale ({rate[0]:.0f} vs {rate[1]:.0f} samples/s), "
              f"{per_channel / rate[0]:.3f} against the mean of the three grey media, one per channel "
              f"({', '.join(f'{r:.0f}' for r in rate[2:5])})")


if __name__ == "__main__":
    sys.exit(main())
