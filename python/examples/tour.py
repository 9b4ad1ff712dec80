"""A tour of Kiri from Python, in notebook-style cells (run it whole, or cell by cell in an
editor that understands `# %%`):

1. render the built-in default scene and the OpenVDB cloud into numpy arrays;
2. sample free paths through a homogeneous medium and plot their histogram against the
   analytic pdf of the seed paper's Gamma-2 law;
3. sweep the seed medium's density K and plot the speed-up of `auto` over `global`.

    python3 python/examples/tour.py [--quick] [--out DIR]

The cloud needs `target/cloud.vdb` (`/usr/bin/python3 tools/make_cloud.py target/cloud.vdb`,
with Debian's python3-openvdb). Figures go to DIR (default `tour-out/`).
"""

# %%
import argparse
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import kiri

REPO = pathlib.Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--quick", action="store_true", help="small images and few samples (a smoke run)")
parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("tour-out"))
args = parser.parse_args()
args.out.mkdir(parents=True, exist_ok=True)
scale = 4 if args.quick else 1


def tonemap(image: np.ndarray) -> np.ndarray:
    """Linear radiance to display sRGB (clipped), for matplotlib."""
    x = np.clip(image, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


# %% 1. Two renders into numpy arrays.
default = kiri.default_scene(res=(256 // scale, 256 // scale))
image, info = kiri.render(default, spp=64 // scale, info=True)
print(f"default scene: {image.shape}, {info['counters']['paths_per_second']:.3g} paths/s, "
      f"mean relative standard error {np.sqrt(info['variance']).mean() / image.mean():.3f}")

cloud_file = REPO / "target" / "cloud.vdb"
if not cloud_file.exists():
    raise SystemExit(f"the cloud needs {cloud_file}: /usr/bin/python3 tools/make_cloud.py {cloud_file}")
cloud = kiri.load_file(REPO / "scenes" / "cloud.toml", res=(384 // scale, 288 // scale))
cloud_image = kiri.render(cloud, spp=64 // scale)

fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
for ax, img, title in [(axes[0], image, "default scene"), (axes[1], cloud_image, "cloud (OpenVDB)")]:
    ax.imshow(tonemap(img))
    ax.set_title(title)
    ax.axis("off")
fig.tight_layout()
fig.savefig(args.out / "renders.png", dpi=120)
print(f"wrote {args.out / 'renders.png'}")

# %% 2. Free paths against the analytic pdf.
# The seed's law at constant τ: σ(s) = τ²s/(τs + 1), so T(t) = (1 + τt)e^(−τt) and the
# free-path pdf is p(t) = −T'(t) = τ²t e^(−τt) (an Erlang-2 / Gamma-2 distribution).
tau = 2.0
medium = {
    "box_min": [-100.0, -100.0, -100.0],
    "box_max": [100.0, 100.0, 100.0],
    "albedo": 0.9,
    "density": {"type": "constant", "value": tau},
    "model": {"type": "gamma2"},
    "majorant": {"structure": "auto"},
}
t, counters = kiri.sample_free_paths(medium, 200_000 // scale, origin=(0, 0, 0), seed=1)
grid = np.linspace(0, 5, 400)
fig, ax = plt.subplots(figsize=(6, 4))
ax.hist(t, bins=120, range=(0, 5), density=True, alpha=0.5, label=f"Kiri, {len(t):,} free paths")
ax.plot(grid, tau**2 * grid * np.exp(-tau * grid), "k", label=r"$p(t) = \tau^2 t\,e^{-\tau t}$")
ax.plot(grid, tau * np.exp(-tau * grid), "k--", lw=0.8, label="exponential of the same τ")
ax.set_xlabel("free path t")
ax.set_ylabel("density")
ax.legend()
fig.tight_layout()
fig.savefig(args.out / "free-paths.png", dpi=120)
print(f"wrote {args.out / 'free-paths.png'} ({counters['null_collisions'] / counters['flights']:.2f} nulls per flight)")

# %% 3. The speed-up of `auto` over `global` as the medium gets denser.
# Both methods render the same scene with the same seed and spp, alternately, so machine
# drift affects both; the ratio is of paths per second.
ks = [1.0, 3.0, 10.0, 30.0] if not args.quick else [1.0, 10.0]
text = (REPO / "scenes" / "default.toml").read_text()
speedups = []
for k in ks:
    import tomllib

    d = tomllib.loads(text)
    d["medium"]["density"]["K"] = k
    rates = {}
    for method in ["global", "auto"]:
        scene = kiri.load_dict(d, res=(128 // scale, 128 // scale), majorant=method)
        kiri.render(scene, spp=1, progress=False)  # warm caches
        started = time.perf_counter()
        _, info = kiri.render(scene, spp=16 // scale, info=True, progress=False)
        rates[method] = info["counters"]["paths_per_second"]
    speedups.append(rates["auto"] / rates["global"])
    print(f"K = {k:5.1f}: global {rates['global']:.3g} paths/s, auto {rates['auto']:.3g} paths/s, "
          f"speed-up {speedups[-1]:.2f}x")
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(ks, speedups, "o-")
ax.set_xscale("log")
ax.axhline(1.0, color="grey", lw=0.8)
ax.set_xlabel("K (density scale of the seed medium, E = 10)")
ax.set_ylabel("paths/s of auto ÷ global")
fig.tight_layout()
fig.savefig(args.out / "auto-speedup.png", dpi=120)
print(f"wrote {args.out / 'auto-speedup.png'}")
