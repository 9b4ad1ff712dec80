"""Speed and noise of Kiri against Mitsuba 3 on the cornell-fog scene with an exponential medium.

The scene is `scenes/cornell-fog.toml` read as it stands — the Cornell box of rectangles, its
area light and the fog box of octave noise (τ = K·p^E) — with two changes that let Mitsuba
render the same picture: the free-path law is exponential, and the density is the very grid
Kiri builds from the noise, written as a Mitsuba `.vol` file by Kiri's own code
(`examples/density_to_vol.rs`) and read by both renderers (same voxels, same cell-centred
trilinear lookup, scale K in both). Both render at the same resolution and spp with no Russian
roulette and `max_depth` 1000 (Kiri: `volpath`, the majorant structure its cost model picks;
Mitsuba: `volpath`, `rr_depth` 1000, its global majorant), each `--seeds` times with
independent seeds, the two renderers interleaved so that the load of a shared machine falls on
both alike. Mitsuba runs its best CPU variant: `llvm_ad_rgb` when libLLVM loads, else
`scalar_rgb` (`--variant` chooses); a one-sample render first compiles its kernels, and that
time is reported but not counted.

Mitsuba renders two configurations (`--mitsuba`): `nee`, its default, with next-event
estimation from medium points — which in Mitsuba 3.9.1 is biased low where a medium comes close
to an area light, as the fog here does (its top is 0.003 below the lamp), so its image is about
a quarter darker than Kiri's (see `tools/mitsuba_world_crosscheck.py`, scene fog-at-lamp); and
`phase`, the fog's `sample_emitters = false`, which finds the lamp from the fog by phase sampling
only: unbiased (its image agrees with Kiri's), but noisier. Neither is the same estimator as
Kiri's, so the variance ratios compare methods as well as implementations.

Printed: wall clock and samples/s (pixel samples per second of the render itself: Kiri's own
`wall=` figure and the time of `mi.render`, neither counting the scene's loading; Kiri's whole
process time is shown beside it) of each and their ratio; the mean over pixels and
channels of the per-pixel variance of one render's estimate, from the spread across seeds, for
each and their ratio with a 95% interval (pixels are independent; the two renderers' errors add
in quadrature on the log-ratio); the samples/s ratio over the variance ratio (how much faster
Kiri reaches equal noise); whether the target (Kiri ≥ 3× Mitsuba's samples/s at no more
per-pixel variance) is met; and the image means with the z of their difference (unbiased
estimators agree within their noise; Mitsuba's `nee` does not, above).

    pip install mitsuba==3.9.1 numpy
    cargo build --release && cargo build --release --example density_to_vol
    python3 tools/cornell_fog_vs_mitsuba.py target/release/kiri [--res 96] [--spp 8] [--seeds 8]

The exporter is looked for as `examples/density_to_vol` beside the Kiri binary (`--exporter`
overrides). Work files (scene files, the grid, every render) go to `--work` (default a new
folder under the system's temporary directory).
"""
import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np

SCENE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes", "cornell-fog.toml")


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("kiri", help="the kiri binary (target/release/kiri)")
    p.add_argument("--exporter", help="examples/density_to_vol binary (default: beside kiri)")
    p.add_argument("--res", type=int, default=96, help="image width and height (default 96)")
    p.add_argument("--spp", type=int, default=8, help="samples per pixel of each render (default 8)")
    p.add_argument("--seeds", type=int, default=8, help="independent renders per renderer (default 8, at least 2)")
    p.add_argument("--mitsuba", default="nee,phase",
                   help="Mitsuba configurations, comma-separated: nee (default NEE), phase (no NEE from the medium)")
    p.add_argument("--variant", default="auto", help="Mitsuba variant: auto (llvm_ad_rgb, else scalar_rgb) or a name")
    p.add_argument("--work", help="work folder (default: a new temporary one)")
    p.add_argument("--kiri-majorant", help="Kiri's majorant structure (default: the scene's, auto)")
    a = p.parse_args()
    if a.seeds < 2:
        p.error("--seeds must be at least 2: the variance comes from the spread across seeds")
    return a


# ---------------------------------------------------------------------------------------------
# The scene: cornell-fog.toml, exponential, its density as a .vol grid.

def export_density(exporter, scene_path, medium, vol):
    run = subprocess.run([exporter, scene_path, medium, vol], capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"{exporter} failed (status {run.returncode}):\n{run.stderr}")
    w = run.stdout.split()
    # scale S box x0 y0 z0 x1 y1 z1 res nx ny nz lookup L
    if len(w) != 15 or w[0] != "scale" or w[2] != "box" or w[9] != "res" or w[13] != "lookup":
        sys.exit(f"unexpected output from {exporter}: {run.stdout!r}")
    return {"scale": float(w[1]), "box_min": [float(x) for x in w[3:6]], "box_max": [float(x) for x in w[6:9]],
            "res": [int(x) for x in w[10:13]], "lookup": w[14]}


def exponential_scene(scene, density, vol, res, spp):
    """The scene with the medium's law exponential and its density the exported grid."""
    if len(scene.get("medium", [])) != 1:
        sys.exit(f"{SCENE}: expected one [[medium]], found {len(scene.get('medium', []))}")
    m = scene["medium"][0]
    m["model"] = {"type": "exponential"}
    m.pop("first_flight", None)  # the exponential law has no memory: the convention is moot
    m["density"] = {"type": "vol", "path": vol}
    m["scale"] = density["scale"]
    m["box_min"], m["box_max"] = density["box_min"], density["box_max"]
    m["lookup"] = density["lookup"]
    scene["render"] = {"spp": spp, "max_depth": 1000, "russian_roulette": False}
    scene["camera"]["width"] = scene["camera"]["height"] = res
    return scene


def toml_dump(d):
    """TOML text of a parsed scene: scalars first, then sub-tables and arrays of tables."""
    out = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        raise TypeError(type(v))

    def table(prefix, t):
        for k, v in t.items():
            if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict)):
                out.append(f"{k} = {value(v)}")
        for k, v in t.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                out.append(f"\n[{name}]")
                table(name, v)
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    out.append(f"\n[[{name}]]")
                    table(name, item)

    table("", d)
    return "\n".join(out) + "\n"


def mitsuba_dict(mi, scene, density, vol, res, spp):
    T = mi.ScalarTransform4f
    rgb = lambda v: {"type": "rgb", "value": [float(v)] * 3 if isinstance(v, (int, float)) else list(v)}

    def unsupported(what):
        sys.exit(f"{SCENE}: {what} is not translated to Mitsuba by this script")

    def transform(t):
        x = T()
        if not t:
            return x
        if "matrix" in t:
            unsupported("a shape's transform matrix")
        if "translate" in t:
            x = x.translate(t["translate"])
        rot = t.get("rotate", [])
        for r in [rot] if isinstance(rot, dict) else rot:
            x = x.rotate(r["axis"], r["degrees"])
        if "scale" in t:
            s = t["scale"]
            x = x.scale([s] * 3 if isinstance(s, (int, float)) else s)
        return x

    cam = scene["camera"]
    if cam.get("type") != "perspective":
        unsupported(f"camera type {cam.get('type')!r}")
    materials = {}
    for m in scene.get("material", []):
        if m["type"] != "diffuse" or m.get("two_sided"):
            unsupported(f"material {m['name']!r} of type {m['type']!r}")
        materials[m["name"]] = {"type": "diffuse", "reflectance": rgb(m["reflectance"])}
    med = scene["medium"][0]
    phase = med.get("phase", {"type": "isotropic"})
    lo, hi = np.array(density["box_min"]), np.array(density["box_max"])
    medium = {
        "type": "heterogeneous", "albedo": rgb(med["albedo"]), "scale": density["scale"],
        "phase": {"type": "hg", "g": phase["g"]} if phase["type"] == "hg" else {"type": "isotropic"},
        "sigma_t": {"type": "gridvolume", "filename": vol, "use_grid_bbox": False,
                    "filter_type": "trilinear" if density["lookup"] == "trilinear" else "nearest",
                    "to_world": T().translate(lo.tolist()).scale((hi - lo).tolist())},
    }
    d = {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": 1000, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": cam["fov"], "fov_axis": "x",
            "to_world": T().look_at(origin=cam["origin"], target=cam["target"], up=cam.get("up", [0, 1, 0])),
            "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
    }
    for i, s in enumerate(scene["shape"]):
        kind = s["type"]
        if kind == "rectangle":
            shape = {"type": "rectangle", "to_world": transform(s.get("transform"))}
        elif kind == "box":
            bmin, bmax = np.array(s.get("min", [-1.0] * 3)), np.array(s.get("max", [1.0] * 3))
            box = T().translate(((bmin + bmax) / 2).tolist()).scale(((bmax - bmin) / 2).tolist())
            shape = {"type": "cube", "to_world": transform(s.get("transform")) @ box}
        else:
            unsupported(f"shape type {kind!r}")
        shape["bsdf"] = materials[s["material"]] if "material" in s else {"type": "null"}
        if "emission" in s:
            if s.get("two_sided_emission"):
                unsupported("two-sided emission")
            shape["emitter"] = {"type": "area", "radiance": rgb(s["emission"])}
        if s.get("exterior"):
            unsupported("a shape's exterior medium")
        if s.get("interior"):
            if s["interior"] != med.get("name", "medium"):
                unsupported(f"interior {s['interior']!r}")
            shape["interior"] = medium
        d[f"shape{i}"] = shape
    if scene.get("light"):
        unsupported("a [[light]]")
    return d


# ---------------------------------------------------------------------------------------------

def kiri_render(kiri, scene_path, seed, out, majorant=None):
    """Renders (with the majorant structure `majorant`, None: the scene's); returns Kiri's own
    render time (its summary's `wall=`, loading excluded, as Mitsuba's `mi.render` excludes
    `load_dict`) and the whole process's."""
    t = time.perf_counter()
    extra = ["--majorant", majorant] if majorant else []
    run = subprocess.run([kiri, "render", scene_path, "--seed", str(seed), "-o", out, "--quiet", *extra],
                         capture_output=True, text=True)
    process = time.perf_counter() - t
    if run.returncode != 0:
        sys.exit(f"kiri failed on {scene_path} (status {run.returncode}):\n{run.stderr}")
    m = re.search(r"\bwall=([0-9.]+)s", run.stdout)
    if not m:
        sys.exit(f"no wall=...s in kiri's summary line:\n{run.stdout}")
    return float(m.group(1)), process


def choose_variant(mi, wanted):
    if wanted != "auto":
        mi.set_variant(wanted)
        return wanted
    try:
        mi.set_variant("llvm_ad_rgb")
        return "llvm_ad_rgb"
    except Exception as e:  # no libLLVM: Dr.Jit cannot JIT-compile for the CPU
        print(f"llvm_ad_rgb unavailable ({str(e).splitlines()[0]}); using scalar_rgb")
        mi.set_variant("scalar_rgb")
        return "scalar_rgb"


MODES = {
    "nee": "next-event estimation from the medium (Mitsuba's default; biased here, see above)",
    "phase": "the medium's sample_emitters = false (lamp found by phase sampling only; unbiased)",
}


def variance_stats(imgs):
    """Mean over pixels and channels of the sample variance across seeds (the variance of one
    render's pixel estimate), and the relative standard error of that mean."""
    v = np.stack(imgs).var(axis=0, ddof=1).ravel()
    return v.mean(), v.std(ddof=1) / math.sqrt(v.size) / v.mean()


def main():
    a = parse_args()
    import mitsuba as mi

    kiri = os.path.abspath(a.kiri)
    exporter = os.path.abspath(a.exporter or os.path.join(os.path.dirname(kiri), "examples", "density_to_vol"))
    for exe, build in [(kiri, "cargo build --release"), (exporter, "cargo build --release --example density_to_vol")]:
        if not os.access(exe, os.X_OK):
            sys.exit(f"{exe} is not an executable: run `{build}` first")
    modes = a.mitsuba.split(",")
    if not modes or any(m not in MODES for m in modes):
        sys.exit(f"--mitsuba takes a comma-separated list of {', '.join(MODES)}; got {a.mitsuba!r}")
    work = os.path.abspath(a.work or tempfile.mkdtemp(prefix="kiri-cornell-fog-vs-mitsuba-"))
    os.makedirs(work, exist_ok=True)

    with open(SCENE, "rb") as f:
        scene = tomllib.load(f)
    vol = os.path.join(work, "fog.vol")
    name = scene["medium"][0].get("name", "medium")
    density = export_density(exporter, os.path.abspath(SCENE), name, vol)
    scene = exponential_scene(scene, density, vol, a.res, a.spp)
    scene_path = os.path.join(work, "cornell-fog-exponential.toml")
    with open(scene_path, "w") as f:
        f.write(toml_dump(scene))

    variant = choose_variant(mi, a.variant)
    loaded, warm = {}, {}
    for mode in modes:
        d = mitsuba_dict(mi, scene, density, vol, a.res, a.spp)
        for shape in d.values():
            if isinstance(shape, dict) and "interior" in shape:
                shape["interior"]["sample_emitters"] = mode == "nee"
        loaded[mode] = mi.load_dict(d)
        t = time.perf_counter()
        np.array(mi.render(loaded[mode], spp=1, seed=10**6))
        warm[mode] = time.perf_counter() - t

    print(f"{os.path.relpath(SCENE)} with the exponential law; density: Kiri's noise grid "
          f"{'x'.join(map(str, density['res']))} as .vol, scale {density['scale']:g}, {density['lookup']}")
    print(f"{a.res}x{a.res}, {a.spp} spp, {a.seeds} seeds each, no Russian roulette, max_depth 1000; "
          f"Mitsuba {mi.__version__} {variant} (first one-sample render, compiling: "
          + ", ".join(f"{m} {warm[m]:.1f} s" for m in modes) + ")")
    read = lambda p: np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]
    imgs = {r: [] for r in ["kiri"] + modes}
    wall = {r: 0.0 for r in imgs}
    kiri_process = 0.0
    # Interleaved, so that a change in the machine's load falls on every renderer alike.
    for i in range(a.seeds):
        out = os.path.join(work, f"kiri-{i}.exr")
        render_s, process_s = kiri_render(kiri, scene_path, 1 + i, out, a.kiri_majorant)
        wall["kiri"] += render_s
        kiri_process += process_s
        imgs["kiri"].append(read(out))
        for mode in modes:
            t = time.perf_counter()
            img = np.array(mi.render(loaded[mode], spp=a.spp, seed=1 + i), dtype=np.float64)[..., :3]
            wall[mode] += time.perf_counter() - t
            mi.Bitmap(img.astype(np.float32)).write(os.path.join(work, f"mitsuba-{mode}-{i}.exr"))
            imgs[mode].append(img)

    samples = a.res * a.res * a.spp * a.seeds
    rate = {r: samples / wall[r] for r in imgs}
    var = {r: variance_stats(imgs[r]) for r in imgs}
    means = {r: np.mean(imgs[r], axis=0) for r in imgs}
    fmt = lambda v: "(" + ", ".join(f"{x:.4f}" for x in v) + ")"
    print(f"kiri           {wall['kiri'] / a.seeds:8.2f} s per render, {rate['kiri'] / 1e3:8.1f} k samples/s, "
          f"mean per-pixel variance {var['kiri'][0]:.4g}, image mean {fmt(means['kiri'].mean(axis=(0, 1)))}  "
          f"[the process: {kiri_process / a.seeds:.2f} s per render, loading the scene included]")
    for mode in modes:
        ratio = var["kiri"][0] / var[mode][0]
        half = 1.96 * math.hypot(var["kiri"][1], var[mode][1])
        speed = rate["kiri"] / rate[mode]
        # Image means: the pixels are independent, so the variance of a mean is the sum of the
        # pixels' variances of the seed-averaged estimates over the pixel count squared.
        n = a.res * a.res
        sd = np.sqrt((np.stack(imgs["kiri"]).var(axis=0, ddof=1) + np.stack(imgs[mode]).var(axis=0, ddof=1)
                      ).sum(axis=(0, 1)) / a.seeds) / n
        z = (means["kiri"].mean(axis=(0, 1)) - means[mode].mean(axis=(0, 1))) / sd
        print(f"mitsuba {mode:6s} {wall[mode] / a.seeds:8.2f} s per render, {rate[mode] / 1e3:8.1f} k samples/s, "
              f"mean per-pixel variance {var[mode][0]:.4g}, image mean {fmt(means[mode].mean(axis=(0, 1)))}  "
              f"[{MODES[mode]}]")
        met = speed >= 3 and ratio <= 1
        print(f"  kiri / mitsuba {mode}: samples/s {speed:.2f}, per-pixel variance {ratio:.3f} "
              f"(95% {ratio * math.exp(-half):.3f}-{ratio * math.exp(half):.3f}), equal-noise speed-up "
              f"{speed / ratio:.2f}; image means differ by z {fmt(z)}; target (>= 3x samples/s at no more "
              f"variance) {'met' if met else 'not met'}")


if __name__ == "__main__":
    main()
