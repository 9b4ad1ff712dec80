"""Cross-check Kiri's world (surfaces, materials, lights, media bounded by shapes) against
Mitsuba 3, pixel by pixel, on small scenes both can render. Every medium is exponential (Kiri's
`[medium.model] type = "exponential"`), so the two renderers estimate the same integral. Each
scene is written once in a neutral form below and converted to a Kiri TOML file (in the work
directory) and to a Mitsuba dictionary (`mi.load_dict`):

  cornell        a diffuse Cornell box of rectangles (open front) lit by a rectangle area light
  sphere-fog     the same box with a homogeneous medium (RGB albedo, Henyey–Greenstein phase)
                 inside an index-matched sphere (Kiri: a shape with no material and an interior
                 medium; Mitsuba: a sphere with a `null` BSDF and an interior medium)
  sphere-grid    the same with a heterogeneous medium from a .vol grid written by Mitsuba
  glass          a smooth dielectric sphere (η = 1.5) and a diffuse sphere on a diffuse floor
                 under a constant environment
  point          the box lit by a point light only (Mitsuba's `point`, `intensity` in W/sr)
  spot           by a spot light aimed at the floor, the cone's edge in view (Mitsuba's `spot`:
                 full intensity within `beam_width`, linear in the angle down to 0 at
                 `cutoff_angle`)
  directional    by a directional light entering through the open front (Mitsuba's
                 `directional`: `direction` is the way the light travels, `irradiance` in W/m²)
  fog-at-lamp    a homogeneous medium in a sphere whose top is 0.05 below the area light, where
                 Mitsuba 3.9.1's next-event estimation from medium points is biased (below);
                 Mitsuba renders it with the medium's `sample_emitters = false` (emitters found
                 by phase sampling only: unbiased, noisier)
  mixed          the area, point, spot and directional lights together, with a homogeneous
                 medium in the sphere (backward-scattering phase): Kiri chooses among the lights
                 by power, so its light-sampling probabilities and MIS weights are not 1 here,
                 and next-event estimation reaches every kind of light from inside a medium

    pip install mitsuba==3.9.1 numpy
    cargo build --release
    python3 tools/mitsuba_world_crosscheck.py target/release/kiri [work-dir] [scene ...]

Both renderers trace unidirectional paths with next-event estimation and no Russian roulette
(Kiri: `russian_roulette = false`, `max_depth = 1000`; Mitsuba: `path`, or `volpath` where
there is a medium, with `max_depth = 1000` and `rr_depth = 1000`), but they choose lights
differently (Kiri by power, Mitsuba uniformly) and weigh strategies differently, so their
per-pixel variances differ and each is measured: Kiri writes the variance of its estimate
(`--variance`, sample variance / spp); Mitsuba renders SPP independent one-sample images (one
seed each) whose per-pixel mean and sample variance / SPP are accumulated here. Mitsuba runs the
`scalar_rgb` variant.

The test, per scene: z = (kiri − mitsuba) / sqrt(var_kiri + var_mitsuba) per pixel and channel,
and the same for the sum over each 6×6 block of pixels and over the whole image, per channel
(the pixels are independent, so the variances of a sum add; the sums see a small bias spread
over many pixels that no single pixel shows). A pixel whose estimates have no variance in
either renderer (one that sees only the constant environment) must be equal in both instead
(to a relative 1e-6, or 1e-9 absolute).
The scene fails if any |z| exceeds the two-sided Šidák-corrected critical value for a
family-wise false-alarm rate of 1% over its n z-tests, z_crit = Φ⁻¹(1 − α/2) with
α = 1 − 0.99^(1/n) (Šidák's inequality holds for correlated two-sided normal tests — a pixel's
three channels, a block and its pixels — so the rate is at most 1%). Both variances are sample
variances over SPP samples (a thousand degrees of freedom), so the normal quantile is used.
Kiri renders with seed SEED; Mitsuba's one-sample renders take the seeds SEED·SPP + i.

How small a difference it sees (measured when it was written, by changing one parameter on
Mitsuba's side only): the lamp's radiance +1%, one albedo channel −2%, g 0.5 → 0.4, the spot's
beam width 14° → 16°, its cutoff 32° → 31°, η 1.5 → 1.45, the directional irradiance +2%, the
point light moved by 0.05, the grid's box stretched 8% along z or mirrored in x: each fails.
A 3% change of σ_t in the optically thick fog sphere does not.

Mitsuba 3.9.1's volume integrators (`volpath`, `volpathmis`, `prbvolpath` alike) are biased low
where a medium lit by an area light comes close to it (`tools/mitsuba_medium_nee_bias.py`).
With the fog-at-lamp sphere, single scattering only, a black lamp and no walls, the red
channel's image mean is 0.1366 by an independent numerical integration, 0.1371 by Kiri's
volpath, 0.1367 by its analog walk, 0.1365 by Mitsuba with the medium's
`sample_emitters = false`, but 0.1290 by Mitsuba's default, which at the top of the sphere,
under the lamp, gives about a third of the radiance. A point light in the lamp's place agrees,
and so do area lights 0.65 away (sphere-fog). The other scenes keep their media far from the
lamp; fog-at-lamp checks Kiri where Mitsuba's default cannot.

On failure the two images and a map of max |z| per pixel are left in the work directory
(`<scene>-kiri.exr`, `<scene>-mitsuba.exr`, `<scene>-z.exr`).
"""
import os
import subprocess
import sys
import tempfile
import time
from statistics import NormalDist

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
T = mi.ScalarTransform4f

SIZE, SPP = 24, 1024
SEED = 5  # Kiri's seed; Mitsuba's one-sample renders take seeds SEED·SPP + 0 … SPP − 1
BLOCK = 6  # block means over BLOCK × BLOCK pixels are tested too
FAMILY_ALPHA = 0.01

# ---------------------------------------------------------------------------------------------
# The scenes, in a neutral form: materials {name: ("diffuse", rgb) | ("dielectric", eta)};
# shapes [{type: rectangle | sphere | box, translate/rotate/scale | center/radius | min/max,
# material, emission, interior}];
# media {name: {sigma_t | grid, albedo, g, box, mitsuba_sample_emitters}}; lights [{type: point | spot | directional |
# constant, ...}]; camera {origin, target, fov (horizontal)}.

BOX_CAMERA = {"origin": [0.0, 0.0, 3.9], "target": [0.0, 0.0, 0.0], "fov": 39.3}
BOX_MATERIALS = {
    "white": ("diffuse", [0.73, 0.73, 0.73]),
    "red": ("diffuse", [0.63, 0.065, 0.05]),
    "green": ("diffuse", [0.14, 0.45, 0.091]),
    "lamp": ("diffuse", [0.78, 0.78, 0.78]),
}
# Each rectangle is the square [-1, 1]² in z = 0 facing +z, turned to face into the box
# (world = translate · rotate · scale · object, in both renderers).
BOX_WALLS = [
    {"type": "rectangle", "material": "white", "translate": [0, -1, 0], "rotate": ([1, 0, 0], -90)},
    {"type": "rectangle", "material": "white", "translate": [0, 1, 0], "rotate": ([1, 0, 0], 90)},
    {"type": "rectangle", "material": "white", "translate": [0, 0, -1]},
    {"type": "rectangle", "material": "red", "translate": [-1, 0, 0], "rotate": ([0, 1, 0], 90)},
    {"type": "rectangle", "material": "green", "translate": [1, 0, 0], "rotate": ([0, 1, 0], -90)},
]
LAMP = {"type": "rectangle", "material": "lamp", "emission": [17.0, 12.0, 4.0],
        "translate": [0, 0.998, 0], "rotate": ([1, 0, 0], 90), "scale": [0.25, 0.2, 1.0]}
# A lamp that phase sampling alone finds often enough for per-pixel z-tests at SPP.
BIG_LAMP = dict(LAMP, emission=[3.0, 2.2, 0.8], scale=[0.7, 0.6, 1.0])
FOG_SPHERE = {"type": "sphere", "center": [0.1, -0.3, 0.0], "radius": 0.65, "interior": "fog"}
FOG_BOX = ([-0.55, -0.95, -0.65], [0.75, 0.35, 0.65])  # the sphere's bounding box


POINT = {"type": "point", "position": [0.3, 0.5, 0.2], "intensity": [3.0, 2.4, 1.8]}
SPOT = {"type": "spot", "position": [-0.2, 0.9, 0.3], "target": [0.3, -1.0, -0.1],
        "intensity": [12.0, 10.0, 8.0], "cutoff_angle": 32.0, "beam_width": 14.0}
DIRECTIONAL = {"type": "directional", "direction": [-0.35, -0.45, -1.0], "irradiance": [2.0, 1.8, 1.5]}


def box_scene(lights=(), shapes=(), media=None):
    return {"camera": BOX_CAMERA, "materials": BOX_MATERIALS, "shapes": BOX_WALLS + list(shapes),
            "media": media or {}, "lights": list(lights)}


def scenes(grid):
    return {
        "cornell": box_scene(shapes=[LAMP]),
        "sphere-fog": box_scene(shapes=[LAMP, FOG_SPHERE], media={
            "fog": {"sigma_t": 3.0, "albedo": [0.9, 0.75, 0.5], "g": 0.5}}),
        "sphere-grid": box_scene(shapes=[LAMP, FOG_SPHERE], media={
            "fog": {"grid": grid, "albedo": [0.8, 0.85, 0.95], "g": 0.0, "box": FOG_BOX}}),
        "glass": {
            "camera": {"origin": [0.0, 1.2, 4.0], "target": [0.0, -0.4, 0.0], "fov": 40.0},
            "materials": {"floor": ("diffuse", [0.6, 0.6, 0.55]), "glass": ("dielectric", 1.5),
                          "red": ("diffuse", [0.7, 0.15, 0.1])},
            "shapes": [
                {"type": "rectangle", "material": "floor", "translate": [0, -1, 0],
                 "rotate": ([1, 0, 0], -90), "scale": [3.0, 3.0, 1.0]},
                {"type": "sphere", "material": "glass", "center": [-0.2, -0.4, 0.2], "radius": 0.6},
                {"type": "sphere", "material": "red", "center": [0.8, -0.7, -0.9], "radius": 0.3},
            ],
            "media": {},
            "lights": [{"type": "constant", "radiance": [1.0, 0.9, 0.8]}],
        },
        "point": box_scene(lights=[POINT]),
        "spot": box_scene(lights=[SPOT]),
        "directional": box_scene(lights=[DIRECTIONAL]),
        # Mitsuba's next-event estimation from the medium is biased here (see the module doc):
        # its medium samples emitters by phase sampling only.
        "fog-at-lamp": box_scene(shapes=[BIG_LAMP, dict(FOG_SPHERE, center=[0.1, 0.3, 0.0])], media={
            "fog": {"sigma_t": 2.0, "albedo": [0.9, 0.8, 0.7], "g": 0.3, "mitsuba_sample_emitters": False}}),
        "mixed": box_scene(lights=[POINT, SPOT, DIRECTIONAL], shapes=[LAMP, FOG_SPHERE], media={
            "fog": {"sigma_t": 1.5, "albedo": [0.95, 0.9, 0.8], "g": -0.3}}),
    }


def write_grid(path):
    """A smooth 16³ density (maximum 12/unit) written by Mitsuba's own .vol writer."""
    n = 16
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    v = (2.0 + 1.5 * np.sin(x / 2.0) * np.cos(y / 3.0) + 0.5 * np.sin(z / 1.7)).clip(0) * 3.0
    mi.VolumeGrid(v.astype(np.float32)[..., np.newaxis]).write(path)


# ---------------------------------------------------------------------------------------------
# Kiri: the scene as TOML.

def toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(float(v))


def kiri_toml(scene, out):
    cam = scene["camera"]
    lines = [
        "[render]", f"spp = {SPP}", f"seed = {SEED}", "max_depth = 1000", "russian_roulette = false",
        f"output = {toml_value(out)}", "",
        "[camera]", 'type = "perspective"', f"origin = {toml_value(cam['origin'])}",
        f"target = {toml_value(cam['target'])}", f"fov = {toml_value(cam['fov'])}",
        f"width = {SIZE}", f"height = {SIZE}", "",
    ]
    for name, (kind, value) in scene["materials"].items():
        lines += ["[[material]]", f"name = {toml_value(name)}", f"type = {toml_value(kind)}",
                  ("reflectance = " if kind == "diffuse" else "eta = ") + toml_value(value), ""]
    for s in scene["shapes"]:
        lines += ["[[shape]]", f"type = {toml_value(s['type'])}"]
        if s["type"] == "sphere":
            lines += [f"center = {toml_value(s['center'])}", f"radius = {toml_value(s['radius'])}"]
        if s["type"] == "box":
            lines += [f"min = {toml_value(s['min'])}", f"max = {toml_value(s['max'])}"]
        for key in ("material", "interior", "emission"):
            if key in s:
                lines.append(f"{key} = {toml_value(s[key])}")
        parts = []
        if "translate" in s:
            parts.append(f"translate = {toml_value(s['translate'])}")
        if "rotate" in s:
            axis, degrees = s["rotate"]
            parts.append(f"rotate = {{ axis = {toml_value(axis)}, degrees = {toml_value(degrees)} }}")
        if "scale" in s:
            parts.append(f"scale = {toml_value(s['scale'])}")
        if parts:
            lines.append("transform = { " + ", ".join(parts) + " }")
        lines.append("")
    for name, m in scene["media"].items():
        lines += ["[[medium]]", f"name = {toml_value(name)}", f"albedo = {toml_value(m['albedo'])}"]
        if "box" in m:
            lines += [f"box_min = {toml_value(m['box'][0])}", f"box_max = {toml_value(m['box'][1])}"]
        if "grid" in m:
            lines += ["[medium.density]", 'type = "vol"', f"path = {toml_value(m['grid'])}"]
        else:
            lines += ["[medium.density]", 'type = "constant"', f"value = {toml_value(m['sigma_t'])}"]
        lines += ["[medium.model]", 'type = "exponential"']
        if m["g"] != 0.0:
            lines += ["[medium.phase]", 'type = "hg"', f"g = {toml_value(m['g'])}"]
        lines.append("")
    for light in scene["lights"]:
        lines += ["[[light]]"] + [f"{k} = {toml_value(v)}" for k, v in light.items()] + [""]
    return "\n".join(lines)


def kiri_render(kiri, work, name, scene):
    out = os.path.join(work, f"{name}-kiri.exr")
    path = os.path.join(work, f"{name}.toml")
    with open(path, "w") as f:
        f.write(kiri_toml(scene, out))
    run = subprocess.run([kiri, "render", path, "--variance", "--quiet"], capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"kiri failed on {path} (status {run.returncode}):\n{run.stderr}")
    read = lambda p: np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]
    return read(out), read(out[:-4] + ".variance.exr")


# ---------------------------------------------------------------------------------------------
# Mitsuba: the scene as a dictionary.

def rgb(v):
    return {"type": "rgb", "value": list(v)}


def mitsuba_dict(scene):
    cam = scene["camera"]
    media = {}
    for name, m in scene["media"].items():
        phase = {"type": "hg", "g": m["g"]} if m["g"] != 0.0 else {"type": "isotropic"}
        if "grid" in m:
            lo, hi = np.array(m["box"][0]), np.array(m["box"][1])
            media[name] = {
                "type": "heterogeneous", "albedo": rgb(m["albedo"]), "scale": 1.0, "phase": phase,
                "sigma_t": {"type": "gridvolume", "filename": m["grid"], "filter_type": "trilinear",
                            "use_grid_bbox": False,
                            "to_world": T().translate(lo.tolist()).scale((hi - lo).tolist())},
            }
        else:
            media[name] = {"type": "homogeneous", "sigma_t": m["sigma_t"], "albedo": rgb(m["albedo"]),
                           "phase": phase}
        media[name]["sample_emitters"] = m.get("mitsuba_sample_emitters", True)
    d = {
        "type": "scene",
        "integrator": {"type": "volpath" if media else "path", "max_depth": 1000, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": cam["fov"], "fov_axis": "x",
            "to_world": T().look_at(origin=cam["origin"], target=cam["target"], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": SIZE, "height": SIZE, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": 1},
        },
    }
    for i, s in enumerate(scene["shapes"]):
        if s["type"] == "sphere":
            shape = {"type": "sphere", "center": s["center"], "radius": s["radius"]}
        elif s["type"] == "box":
            lo, hi = np.array(s["min"]), np.array(s["max"])
            to_world = T().translate(((lo + hi) / 2).tolist()).scale(((hi - lo) / 2).tolist())
            shape = {"type": "cube", "to_world": to_world}
        else:
            t = T()
            if "translate" in s:
                t = t.translate(s["translate"])
            if "rotate" in s:
                t = t.rotate(s["rotate"][0], s["rotate"][1])
            if "scale" in s:
                t = t.scale(s["scale"])
            shape = {"type": "rectangle", "to_world": t}
        if "material" in s:
            kind, value = scene["materials"][s["material"]]
            shape["bsdf"] = ({"type": "diffuse", "reflectance": rgb(value)} if kind == "diffuse"
                             else {"type": "dielectric", "int_ior": value, "ext_ior": 1.0})
        else:
            shape["bsdf"] = {"type": "null"}
        if "emission" in s:
            shape["emitter"] = {"type": "area", "radiance": rgb(s["emission"])}
        if "interior" in s:
            shape["interior"] = media[s["interior"]]
        d[f"shape{i}"] = shape
    for i, light in enumerate(scene["lights"]):
        kind = light["type"]
        if kind == "constant":
            e = {"type": "constant", "radiance": rgb(light["radiance"])}
        elif kind == "point":
            e = {"type": "point", "position": light["position"], "intensity": rgb(light["intensity"])}
        elif kind == "spot":
            e = {"type": "spot", "intensity": rgb(light["intensity"]),
                 "cutoff_angle": light["cutoff_angle"], "beam_width": light["beam_width"],
                 "to_world": T().look_at(origin=light["position"], target=light["target"], up=[0, 1, 0])}
        elif kind == "directional":
            e = {"type": "directional", "direction": light["direction"],
                 "irradiance": rgb(light["irradiance"])}
        else:
            raise ValueError(kind)
        d[f"light{i}"] = e
    return d


def mitsuba_render(scene):
    """Per-pixel mean and variance of the mean over SPP one-sample renders."""
    loaded = mi.load_dict(mitsuba_dict(scene))
    total = np.zeros((SIZE, SIZE, 3))
    total2 = np.zeros((SIZE, SIZE, 3))
    for i in range(SPP):
        x = np.array(mi.render(loaded, spp=1, seed=SEED * SPP + i), dtype=np.float64)[..., :3]
        total += x
        total2 += x * x
    mean = total / SPP
    var = np.maximum(total2 / SPP - mean * mean, 0.0) * SPP / (SPP - 1) / SPP
    return mean, var


# ---------------------------------------------------------------------------------------------

def compare(name, k, var_k, m, var_m, work):
    var = var_k + var_m
    noisy = var > 0
    z_pix = np.zeros_like(k)
    z_pix[noisy] = (k[noisy] - m[noisy]) / np.sqrt(var[noisy])
    # Block sums and the image sum, per channel: the pixels are independent, so variances add.
    blocks = lambda a: a.reshape(SIZE // BLOCK, BLOCK, SIZE // BLOCK, BLOCK, 3).sum(axis=(1, 3)).reshape(-1, 3)
    diff_sums = np.concatenate([blocks(k - m), (k - m).sum(axis=(0, 1))[None]])
    var_sums = np.concatenate([blocks(var), var.sum(axis=(0, 1))[None]])
    z_mean = diff_sums[var_sums > 0] / np.sqrt(var_sums[var_sums > 0])
    tests = int(noisy.sum()) + z_mean.size
    alpha = 1 - (1 - FAMILY_ALPHA) ** (1 / tests)
    z_crit = NormalDist().inv_cdf(1 - alpha / 2)
    # Noiseless pixels: the same constant in both, up to f32 rounding of the radiance (a
    # relative 1e-6, and 1e-9 absolute for values that are all but 0).
    rel = np.maximum(np.abs(k - m) - 1e-9, 0) / np.maximum(np.abs(m), 1e-30)
    silent_err = float(rel[~noisy].max()) if (~noisy).any() else 0.0
    worst = np.unravel_index(np.argmax(np.abs(z_pix)), z_pix.shape)
    max_pix, max_mean = float(np.abs(z_pix).max()), float(np.abs(z_mean).max())
    ok = max(max_pix, max_mean) <= z_crit and silent_err <= 1e-6
    ratio = float(var_k[noisy].mean() / var_m[noisy].mean()) if noisy.any() else float("nan")
    print(f"{name:12s} {'ok  ' if ok else 'FAIL'} {tests} z-tests, critical {z_crit:.2f}; "
          f"max |z| pixels {max_pix:.2f} (at x {worst[1]}, y {worst[0]}, channel {worst[2]}), "
          f"block and image means {max_mean:.2f}; means kiri {_fmt(k.mean(axis=(0, 1)))} "
          f"mitsuba {_fmt(m.mean(axis=(0, 1)))}; variance kiri/mitsuba {ratio:.2f}"
          + (f"; noiseless pixels differ by up to {silent_err:.3g} (relative)" if silent_err else ""))
    if not ok:
        mi.Bitmap(m.astype(np.float32)).write(os.path.join(work, f"{name}-mitsuba.exr"))
        mi.Bitmap(np.abs(z_pix).max(axis=2).astype(np.float32)).write(os.path.join(work, f"{name}-z.exr"))
    return ok


def _fmt(v):
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    kiri = os.path.abspath(sys.argv[1])
    if not os.access(kiri, os.X_OK):
        sys.exit(f"{kiri} is not an executable: build Kiri first (cargo build --release)")
    work = os.path.abspath(sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="kiri-mitsuba-world-"))
    os.makedirs(work, exist_ok=True)
    grid = os.path.join(work, "grid.vol")
    write_grid(grid)
    all_scenes = scenes(grid)
    chosen = sys.argv[3:] or list(all_scenes)
    unknown = [n for n in chosen if n not in all_scenes]
    if unknown:
        sys.exit(f"unknown scene(s) {', '.join(unknown)}; the scenes are {', '.join(all_scenes)}")
    print(f"{SIZE}x{SIZE} pixels, {SPP} spp each; family-wise false-alarm rate {FAMILY_ALPHA:.0%} per scene")
    failed = []
    for name in chosen:
        scene = all_scenes[name]
        t0 = time.time()
        k, var_k = kiri_render(kiri, work, name, scene)
        t1 = time.time()
        m, var_m = mitsuba_render(scene)
        t2 = time.time()
        if not compare(name, k, var_k, m, var_m, work):
            failed.append(name)
        print(f"{'':12s}      kiri {t1 - t0:.1f} s, mitsuba {t2 - t1:.1f} s")
    print(f"mitsuba-world-crosscheck: {len(chosen) - len(failed)} passed, {len(failed)} failed"
          + (f" ({', '.join(failed)}; images in {work})" if failed else ""))
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
