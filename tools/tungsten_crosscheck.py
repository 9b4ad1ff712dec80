"""Cross-check Kiri against Tungsten (Bitterli's renderer, the reference implementation of
Bitterli et al. 2018, "A radiative transfer framework for non-exponential media") on
non-exponential media among surfaces: a Cornell box of diffuse walls lit by an area light,
holding a homogeneous gas in an index-matched box, rendered by both from one description.

    pip install numpy OpenEXR
    python3 tools/tungsten_crosscheck.py KIRI TUNGSTEN [work-dir]

(tools/tungsten_crosscheck.sh finds both binaries and calls this.) KIRI is Kiri's binary,
TUNGSTEN the `tungsten` command-line renderer built from its own repository.

Cases: the gas with Tungsten's `exponential`, `erlang` (rate 2, i.e. k = 2) and `davis`
(alpha 2) transmittances. Kiri renders each with its law mapped as below; the non-exponential
cases are also rendered with Kiri's `entry` and `origin` first-flight conventions, which are
not Tungsten's and are expected to fail (they show the test has the power to tell).

Then the four media of Tungsten's own non-exponential example
(data/example-scenes/non-exponential/scene.json: σ_s = 0.5, σ_a = 0, isotropic, with the
`linear`, `quadratic`, `double_exponential` and `pulse` transmittances), each read from that
file when it is found beside the Tungsten binary's checkout (else the same values written here)
and put in this script's Cornell box — a cut-down version of the example, whose 2×2 boxes are
lit by a lamp of area 1.8e-5 (nearly a point light: hopeless noise for a per-pixel test at
low sample counts). Kiri renders them under its `optical-depth` framework with the same
`[medium.transmittance]`, verbatim (τ = σ_t); and, expected to fail, as an exponential medium
of the same σ_t (what a renderer without the framework would draw).

Then (cases voxel_erlang, voxel_davis) a heterogeneous voxel medium: a 16³ grid written as an
OpenVDB file for Tungsten's `voxel` medium read `exact_nearest`, and as the same field for Kiri
(see VOXEL_N below for why Tungsten's trilinear `exact_linear` is not compared). These need a
Tungsten built with OpenVDB and Debian's python3-openvdb.

The mapping. Tungsten's homogeneous medium samples free paths in optical depth u = σ_t·d from
its transmittance and divides by σ_t; a flight from a scattering point follows the "medium"
survival, one from a surface (or the camera) the "surface" (uncorrelated) survival, whose
density is the medium survival over its mean. In distance d:
  erlang(rate λ):  medium survival (1 + λσ_t d) e^{−λσ_t d}, a Gamma(2) law of rate λσ_t,
                   = Kiri's gamma2 with τ = λ σ_t (mean free path 2/τ);
                   surface survival (1 + λσ_t d/2) e^{−λσ_t d} = Kiri's reciprocal first flight.
  davis(α):        medium survival (1 + σ_t d/α)^{−(α+1)} = Kiri's davis with a = α + 1 and
                   τ = σ_t (α + 1)/α (so that τ/a = σ_t/α); surface survival
                   (1 + σ_t d/α)^{−α} = Kiri's reciprocal first flight (1 + τ d/a)^{1−a}.
  exponential:     τ = σ_t.
Tungsten resets the medium's memory at every surface event, an index-matched (forward)
pass-through included, and starts each camera path as from a surface: Kiri's `reciprocal`
convention with its rules at surfaces. Albedo σ_s/σ_t, isotropic phase, in both.

Other conventions matched: a look-at pinhole with a horizontal field of view, box pixel filter
(Tungsten's box spans one pixel), one-sided emitted radiance on the lamp's front, two-sided
diffuse walls (Tungsten's two-sided shading), next-event estimation with MIS in both, a bounce
limit far beyond anything that contributes (Tungsten 1024, Kiri 1000 scattering events).
Tungsten's Russian roulette cannot be turned off (it is unbiased); Kiri's is left off.
Tungsten's adaptive sampling and Sobol sampler are off, so every pixel gets the same count of
independent samples, and it writes the per-pixel variance of its estimate (PFM).

The test: per pixel and channel z = (kiri − tungsten) / sqrt(var_kiri + var_tungsten), both
variances those of the estimates (sample variance / spp); pixels where both are exactly 0
(no light) are left out. A case passes if max |z| stays below the Šidák-corrected two-sided
critical value for a family-wise false-alarm rate of 1% over its tests. Also printed: the ratio
of the image means (kiri / tungsten) and its own z.
"""
import functools
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np
import OpenEXR

print = functools.partial(print, flush=True)  # progress shows when piped to a file

RES = int(os.environ.get("XCHECK_RES", "64"))
SPP = int(os.environ.get("XCHECK_SPP", "1024"))
THREADS = int(os.environ.get("XCHECK_THREADS", "2"))
REUSE = os.environ.get("XCHECK_REUSE") == "1"  # compare the renders already in the work dir
# Kiri's Russian roulette (its default; off unless asked, so that Kiri's estimate is the
# roulette-free one): on for the speed comparison, as Tungsten's always is.
KIRI_RR = os.environ.get("XCHECK_KIRI_RR") == "1"
# Only these of Kiri's renders of each case (comma-separated names, e.g. "optical-depth"); all
# if unset.
VARIANTS = [v for v in os.environ.get("XCHECK_VARIANTS", "").split(",") if v]
ALPHA_FW = 0.01  # family-wise false-alarm rate

SIGMA_T = 1.0  # Tungsten's σ_t (1/length), grey
ALBEDO = 0.9
ERLANG_RATE = 2.0  # Tungsten's erlang "rate" λ: k = 2, medium mean free path 2/(λ σ_t)
DAVIS_ALPHA = 2.0  # Tungsten's davis "alpha"

CAMERA = dict(origin=[0.0, 0.0, 3.9], target=[0.0, 0.0, 0.0], up=[0.0, 1.0, 0.0], fov=39.3)
MEDIUM_BOX = ([-0.999, -0.999, -0.999], [0.999, 0.995, 0.999])
WHITE, RED, GREEN, LAMP = 0.73, [0.63, 0.065, 0.05], [0.14, 0.45, 0.091], 0.78
EMISSION = [17.0, 12.0, 4.0]


def rect(center, u, v):
    """A rectangle centred at `center` spanning ±u, ±v, facing n = u × v (unit)."""
    c, u, v = (np.array(x, dtype=float) for x in (center, u, v))
    n = np.cross(u, v)
    return c, u, v, n / np.linalg.norm(n)


# Walls of [-1, 1]³ facing inwards (open front at z = +1) and the lamp below the ceiling,
# facing down. The u × v order sets each normal.
RECTS = [
    ("white", rect([0, -1, 0], [0, 0, 1], [1, 0, 0]), None),  # floor, +y
    ("white", rect([0, 1, 0], [1, 0, 0], [0, 0, 1]), None),  # ceiling, −y
    ("white", rect([0, 0, -1], [1, 0, 0], [0, 1, 0]), None),  # back, +z
    ("red", rect([-1, 0, 0], [0, 1, 0], [0, 0, 1]), None),  # left, +x
    ("green", rect([1, 0, 0], [0, 0, 1], [0, 1, 0]), None),  # right, −x
    ("lamp", rect([0, 0.998, 0], [0.25, 0, 0], [0, 0, 0.2]), EMISSION),  # lamp, −y
]
REFLECTANCE = {"white": WHITE, "red": RED, "green": GREEN, "lamp": LAMP}


def kiri_matrix(c, u, v, n):
    # Kiri's rectangle is [-1, 1]² in z = 0 facing +z: x ↦ u, y ↦ v, z ↦ n.
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u, v, n, c
    return [float(x) for x in m.flatten()]  # row-major


def tungsten_matrix(c, u, v, n):
    # Tungsten's quad is [-0.5, 0.5]² in y = 0 with edges along x and z and normal
    # edge_z × edge_x: x ↦ 2v, z ↦ 2u gives the normal u × v; y ↦ n keeps it right-handed.
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = 2 * v, n, 2 * u, c
    return [float(x) for x in m.flatten()]  # row-major, as Tungsten's Mat4f


def toml_table(d):
    def value(v):
        return f'"{v}"' if isinstance(v, str) else repr(v)
    return "\n".join(f"{k} = {value(v)}" for k, v in d.items())


def age_case(transmittance, model, tau):
    """Tungsten's `transmittance` against Kiri's seed framework with `[medium.model]` `model`."""
    kiri = {conv: (f'first_flight = "{conv}"', "[medium.model]\n" + model, tau)
            for conv in ["reciprocal", "entry", "origin"]}
    # The same transmittance under Kiri's other framework, verbatim (τ = σ_t).
    kiri["optical-depth"] = 'framework = "optical-depth"', "[medium.transmittance]\n" + toml_table(transmittance), SIGMA_T
    return dict(tungsten=transmittance, sigma_t=SIGMA_T, albedo=ALBEDO, kiri=kiri,
                expected={"reciprocal": True, "entry": False, "origin": False, "optical-depth": True})


# The media of Tungsten's data/example-scenes/non-exponential/scene.json (used when the file is
# not found; `example_media` reads it).
EXAMPLE_MEDIA = {
    "linear": {"sigma_s": 0.5, "sigma_a": 0.0, "transmittance": {"type": "linear", "max_t": 0.75}},
    "quadratic": {"sigma_s": 0.5, "sigma_a": 0.0, "transmittance": {"type": "quadratic", "max_t": 0.75}},
    "double_exponential": {"sigma_s": 0.5, "sigma_a": 0.0,
                           "transmittance": {"type": "double_exponential", "sigma_a": 1, "sigma_b": 10}},
    "pulse": {"sigma_s": 0.5, "sigma_a": 0.0, "transmittance": {"type": "pulse"}},
}


def example_media(tungsten):
    """The example scene's media by transmittance type, from the checkout `tungsten` was built
    in if its example scene is there."""
    d = os.path.dirname(os.path.realpath(tungsten))
    for _ in range(4):
        path = os.path.join(d, "data", "example-scenes", "non-exponential", "scene.json")
        if os.path.exists(path):
            with open(path) as f:
                media = json.load(f)["media"]
            print(f"example media from {path}")
            return {m["transmittance"]["type"]: m for m in media}
        d = os.path.dirname(d)
    print("Tungsten's example scene not found: its media as written in this script")
    return EXAMPLE_MEDIA


def optical_depth_case(medium):
    """A medium of Tungsten's example against Kiri's optical-depth framework (and, expected to
    fail, an exponential medium of the same σ_t)."""
    sigma_t = medium["sigma_s"] + medium["sigma_a"]
    tr = medium["transmittance"]
    family = 'framework = "optical-depth"', "[medium.transmittance]\n" + toml_table(tr), sigma_t
    exponential = 'first_flight = "reciprocal"', '[medium.model]\ntype = "exponential"', sigma_t
    return dict(tungsten=tr, sigma_t=sigma_t, albedo=medium["sigma_s"] / sigma_t,
                kiri={"optical-depth": family, "as-exponential": exponential},
                expected={"optical-depth": True, "as-exponential": tr["type"] == "exponential"})


CASES = {
    "exponential": dict(age_case({"type": "exponential"}, 'type = "exponential"', SIGMA_T),
                        kiri={"reciprocal": ('first_flight = "reciprocal"',
                                             '[medium.model]\ntype = "exponential"', SIGMA_T)},
                        expected={"reciprocal": True}),
    "erlang2": age_case({"type": "erlang", "rate": ERLANG_RATE}, 'type = "gamma2"', ERLANG_RATE * SIGMA_T),
    "davis": age_case({"type": "davis", "alpha": DAVIS_ALPHA}, f'type = "davis"\na = {DAVIS_ALPHA + 1.0}',
                      SIGMA_T * (DAVIS_ALPHA + 1.0) / DAVIS_ALPHA),
}
OPTICAL_DEPTH_CASES = ["linear", "quadratic", "double_exponential", "pulse"]
# The example's media with the exponential transmittance: both of Kiri's frameworks against
# Tungsten at σ_t = 0.5, albedo 1 (a control of everything but the family).
CASES["exponential_example"] = optical_depth_case(
    {"sigma_s": 0.5, "sigma_a": 0.0, "transmittance": {"type": "exponential"}})

# A heterogeneous voxel medium (cases voxel_erlang, voxel_davis): an N³ grid of densities in
# [0, 1] times VOXEL_SIGMA_T (σ_t, 1/length), filling VOXEL_BOX inside the index-matched gas box.
# Tungsten reads grids only from OpenVDB files, and only when built with OpenVDB (its "vdb"
# grid; without it the scene fails to load with an unknown grid type). Of its lookups only
# `exact_nearest` is exact: its `exact_linear` integrates the trilinear field by the trapezoid
# rule per voxel (exact only where σ_t is linear along the ray), so a per-pixel test of Kiri's
# exact trilinear integration against it would test Tungsten's approximation. Its exact_nearest
# field, in index space p (voxel i's centre at p = i), is voxel floor(p + 1/2) over the box
# [0, N] of the active voxels (0 beyond, where voxel N is background): the first voxel's half
# below p = 0 is cut off and half of the background voxel N is inside. Kiri gets exactly that
# field as a nearest-lookup `.vol` grid of 2N half voxels per axis over the same box, half voxel
# j holding voxel floor((j + 1)/2) (0 for j = 2N − 1).
VOXEL_N = 16
VOXEL_SIGMA_T = 8.0
VOXEL_BOX = ([-0.9, -0.9, -0.9], [0.9, 0.9, 0.9])


def voxel_densities():
    """The grid, indexed [x, y, z]: two soft blobs over a thin haze with a ripple, some voxels
    exactly 0 (inactive in the .vdb, 0 in both renderers); the corner voxels are non-zero so the
    active box is the whole grid."""
    i = (np.arange(VOXEL_N) + 0.5) / VOXEL_N
    x, y, z = np.meshgrid(i, i, i, indexing="ij")
    blob = lambda c, r: np.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) / r ** 2)
    g = 0.9 * blob([0.35, 0.4, 0.5], 0.22) + 0.6 * blob([0.7, 0.65, 0.4], 0.15)
    g += 0.05 * (1 + np.sin(11 * x + 7 * y) * np.cos(5 * z))
    g[g < 0.04] = 0.0
    g = np.clip(g, 0.0, 1.0).astype(np.float32)
    for c in [(0, 0, 0), (-1, -1, -1)]:
        g[c] = max(g[c], 0.05)
    return g


def write_vdb(path, g):
    """`g` ([x, y, z]) as the grid "density" of an OpenVDB file, index (i, j, k) ↦ world
    VOXEL_BOX min + (i, j, k)·s, written by Debian's python3-openvdb: this interpreter's if it
    has it, else that of the Python XCHECK_VDB_PYTHON names (default: python3 on PATH)."""
    s = (VOXEL_BOX[1][0] - VOXEL_BOX[0][0]) / VOXEL_N
    npy = path[:-4] + ".npy"
    np.save(npy, g)
    code = f"""
import numpy as np, pyopenvdb as vdb
g = np.load({npy!r})
grid = vdb.FloatGrid()
grid.copyFromArray(g)
grid.name = "density"
o = {VOXEL_BOX[0]!r}
grid.transform = vdb.createLinearTransform([[{s!r}, 0, 0, 0], [0, {s!r}, 0, 0], [0, 0, {s!r}, 0], [o[0], o[1], o[2], 1]])
acc = grid.getConstAccessor()
assert abs(acc.getValue((1, 2, 3)) - float(g[1, 2, 3])) < 1e-7, "copyFromArray is not [x, y, z]"
lo, hi = grid.evalActiveVoxelBoundingBox()
assert tuple(lo) == (0, 0, 0) and tuple(hi) == ({VOXEL_N - 1},) * 3, (lo, hi)
vdb.write({path!r}, grids=[grid])
"""
    for python in [sys.executable, os.environ.get("XCHECK_VDB_PYTHON", "python3")]:
        r = subprocess.run([python, "-c", code], capture_output=True, text=True)
        if r.returncode == 0:
            return
    sys.exit(f"writing {path} needs numpy and pyopenvdb (Debian's python3-openvdb) in this Python or "
             f"in XCHECK_VDB_PYTHON's: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")


def write_half_voxel_vol(path, g):
    """Tungsten's exact_nearest field of `g` as Kiri's nearest `.vol` grid (see above)."""
    n = VOXEL_N
    padded = np.zeros((n + 1,) * 3, dtype=np.float32)
    padded[:n, :n, :n] = g
    j = (np.arange(2 * n) + 1) // 2
    half = padded[np.ix_(j, j, j)]  # [x, y, z]
    data = np.ascontiguousarray(half.transpose(2, 1, 0))  # z slowest, x fastest
    header = b"VOL" + bytes([3]) + np.array([1, 2 * n, 2 * n, 2 * n, 1], dtype="<i4").tobytes()
    header += np.array(VOXEL_BOX[0] + VOXEL_BOX[1], dtype="<f4").tobytes()
    with open(path, "wb") as f:
        f.write(header + data.astype("<f4").tobytes())


def voxel_case(transmittance):
    """The voxel medium with Tungsten's `transmittance` against Kiri's optical-depth framework,
    and, expected to fail, as an exponential medium of the same σ_t field."""
    family = 'framework = "optical-depth"', "[medium.transmittance]\n" + toml_table(transmittance), None
    exponential = 'first_flight = "reciprocal"', '[medium.model]\ntype = "exponential"', None
    return dict(tungsten=transmittance, sigma_t=VOXEL_SIGMA_T, albedo=ALBEDO, grid=True,
                kiri={"optical-depth": family, "as-exponential": exponential},
                expected={"optical-depth": True, "as-exponential": False})


CASES["voxel_erlang"] = voxel_case({"type": "erlang", "rate": ERLANG_RATE})
CASES["voxel_davis"] = voxel_case({"type": "davis", "alpha": DAVIS_ALPHA})


def tungsten_scene(case, out_pfm):
    c = CASES[case]
    transmittance, sigma_t, albedo = c["tungsten"], c["sigma_t"], c["albedo"]
    bsdfs = [{"name": k, "type": "lambert", "albedo": v} for k, v in REFLECTANCE.items()]
    bsdfs.append({"name": "pass", "type": "forward"})
    prims = []
    for mat, r, emission in RECTS:
        p = {"type": "quad", "bsdf": mat, "transform": tungsten_matrix(*r)}
        if emission:
            p["emission"] = emission
        prims.append(p)
    lo, hi = np.array(MEDIUM_BOX[0]), np.array(MEDIUM_BOX[1])
    prims.append({"type": "cube", "bsdf": "pass", "int_medium": "gas",
                  "transform": {"position": ((lo + hi) / 2).tolist(), "scale": (hi - lo).tolist()}})
    medium = {
        "name": "gas", "type": "homogeneous", "density": 1.0,
        "sigma_s": albedo * sigma_t, "sigma_a": (1.0 - albedo) * sigma_t,
        "phase_function": {"type": "isotropic"}, "transmittance": transmittance,
        "max_bounces": 1024,
    }
    if c.get("grid"):
        del medium["density"]
        medium["type"] = "voxel"
        medium["grid"] = {"type": "vdb", "file": os.path.join(os.path.dirname(out_pfm), "voxels.vdb"),
                          "density_name": "density", "normalize_size": False,
                          "integration_method": "exact_nearest", "sampling_method": "exact_nearest"}
    return {
        "media": [medium],
        "bsdfs": bsdfs,
        "primitives": prims,
        "camera": {
            "type": "pinhole", "fov": CAMERA["fov"], "resolution": [RES, RES],
            "reconstruction_filter": "box", "tonemap": "linear",
            "transform": {"position": CAMERA["origin"], "look_at": CAMERA["target"], "up": CAMERA["up"]},
        },
        "integrator": {
            "type": "path_tracer", "min_bounces": 0, "max_bounces": 1024,
            "enable_light_sampling": True, "enable_volume_light_sampling": True,
            "low_order_scattering": True, "include_surfaces": True,
            "enable_consistency_checks": False, "enable_two_sided_shading": True,
        },
        "renderer": {
            "spp": SPP, "spp_step": 64, "adaptive_sampling": False, "stratified_sampler": False,
            "scene_bvh": True, "overwrite_output_files": True, "enable_resume_render": False,
            "output_file": "", "hdr_output_file": "",
            "output_buffers": [{"type": "color", "hdr_output_file": out_pfm, "sample_variance": True}],
        },
    }


def kiri_scene(case, variant, out_exr):
    c = CASES[case]
    key, section, tau = c["kiri"][variant]
    lines = [
        "[render]", f"spp = {SPP}", "max_depth = 1000", f"russian_roulette = {str(KIRI_RR).lower()}", f'output = "{out_exr}"',
        "[camera]", 'type = "perspective"', f"origin = {CAMERA['origin']}", f"target = {CAMERA['target']}",
        f"up = {CAMERA['up']}", f"fov = {CAMERA['fov']}", f"width = {RES}", f"height = {RES}",
    ]
    for name, refl in REFLECTANCE.items():
        lines += ["[[material]]", f'name = "{name}"', 'type = "diffuse"', f"reflectance = {refl}",
                  "two_sided = true"]
    for mat, r, emission in RECTS:
        lines += ["[[shape]]", 'type = "rectangle"', f'material = "{mat}"',
                  f"transform = {{ matrix = {kiri_matrix(*r)} }}"]
        if emission:
            lines.append(f"emission = {emission}")
    lines += ["[[shape]]", 'type = "box"', f"min = {MEDIUM_BOX[0]}", f"max = {MEDIUM_BOX[1]}", 'interior = "gas"',
              "[[medium]]", 'name = "gas"', f"albedo = {c['albedo']!r}", key]
    if c.get("grid"):
        lines += [f"box_min = {VOXEL_BOX[0]}", f"box_max = {VOXEL_BOX[1]}", f"scale = {c['sigma_t']!r}",
                  'lookup = "nearest"', "[medium.density]", 'type = "vol"', 'path = "voxels.vol"']
    else:
        lines += ["[medium.density]", 'type = "constant"', f"value = {tau!r}"]
    lines += ["[medium.phase]", 'type = "isotropic"', section]
    return "\n".join(lines) + "\n"


# Tungsten's example scene itself (case "example"): its four gas-filled Cornell boxes, read from
# the checkout and written for both renderers with these changes, the same in both: RES², SPP,
# a box pixel filter (the example's is a tent), a linear tonemap and a bounce limit of 1024
# (the example's 3 would need both renderers to count bounces alike). Kiri's gas is an
# index-matched box 0.001 inside each Cornell box's walls (Tungsten's gas is entered through the
# box's front wall, a `forward` quad, and kept across the diffuse walls, whose events reset its
# memory as Kiri's crossing of the box does); the two cubes in each box have the gas outside
# them; the lamp (a `null` BSDF in Tungsten, passed through) is black in Kiri — its area,
# 1.8e-5, blocks nothing measurable. Tungsten's `power` becomes radiance power/(π·area).
EXAMPLE = {}


def tungsten_transform(tf):
    """Tungsten's object → world matrix (3×4) of a `transform` object: axes scaled, then
    rotated by its YXZ Euler angles in degrees, then translated."""
    rx, ry, rz = (math.radians(a) for a in tf.get("rotation", [0.0, 0.0, 0.0]))
    c = [math.cos(rx), math.cos(ry), math.cos(rz)]
    s_ = [math.sin(rx), math.sin(ry), math.sin(rz)]
    r = np.array([
        [c[1] * c[2] - s_[1] * s_[0] * s_[2], -c[1] * s_[2] - s_[1] * s_[0] * c[2], -s_[1] * c[0]],
        [c[0] * s_[2], c[0] * c[2], -s_[0]],
        [s_[1] * c[2] + c[1] * s_[0] * s_[2], -s_[1] * s_[2] + c[1] * s_[0] * c[2], c[1] * c[0]],
    ])
    m = np.zeros((3, 4))
    m[:, :3] = r @ np.diag(tf.get("scale", [1.0, 1.0, 1.0]))
    m[:, 3] = tf.get("position", [0.0, 0.0, 0.0])
    return m


def load_example(tungsten):
    d = os.path.dirname(os.path.realpath(tungsten))
    for _ in range(4):
        path = os.path.join(d, "data", "example-scenes", "non-exponential", "scene.json")
        if os.path.exists(path):
            with open(path) as f:
                return json.load(f)
        d = os.path.dirname(d)
    sys.exit("case 'example' needs Tungsten's data/example-scenes/non-exponential/scene.json")


def example_tungsten_scene(out_pfm):
    scene = json.loads(json.dumps(EXAMPLE["scene"]))
    scene["camera"].update({"resolution": [RES, RES], "reconstruction_filter": "box", "tonemap": "linear"})
    scene["integrator"]["max_bounces"] = 1024
    scene["renderer"] = {
        "spp": SPP, "spp_step": 64, "adaptive_sampling": False, "stratified_sampler": False,
        "scene_bvh": True, "overwrite_output_files": True, "enable_resume_render": False,
        "output_file": "", "hdr_output_file": "",
        "output_buffers": [{"type": "color", "hdr_output_file": out_pfm, "sample_variance": True}],
    }
    return scene


def example_kiri_scene(out_exr):
    scene = EXAMPLE["scene"]
    cam = scene["camera"]
    t = cam["transform"]
    lines = [
        "[render]", f"spp = {SPP}", "max_depth = 1000", f"russian_roulette = {str(KIRI_RR).lower()}",
        f'output = "{out_exr}"',
        "[camera]", 'type = "perspective"', f"origin = {t['position']}", f"target = {t['look_at']}",
        f"up = {t['up']}", f"fov = {cam['fov']}", f"width = {RES}", f"height = {RES}",
    ]
    bsdfs = {b["name"]: b for b in scene["bsdfs"]}
    for b in scene["bsdfs"]:
        if b["type"] == "lambert":
            lines += ["[[material]]", f'name = "{b["name"]}"', 'type = "diffuse"',
                      f"reflectance = {b['albedo']}", "two_sided = true"]
    lines += ["[[material]]", 'name = "black"', 'type = "diffuse"', "reflectance = 0.0"]

    def matrix(cols, c):
        m = np.eye(4)
        for i, col in enumerate(cols):
            m[:3, i] = col
        m[:3, 3] = c
        return [float(x) for x in m.flatten()]

    boxes = {}  # medium -> (lo, hi) of its Cornell box, from its front wall
    for p in scene["primitives"]:
        m = tungsten_transform(p["transform"])
        c, e0, e1 = m[:, 3], m[:, 0], m[:, 2]
        bsdf = bsdfs[p["bsdf"]]
        if p["type"] == "quad" and bsdf["type"] == "forward":
            half = np.abs(e0) / 2 + np.abs(e1) / 2  # the wall spans the box's x and y
            lo, hi = c - half, c + half
            lo[2], hi[2] = -1.0, c[2]  # back walls at z = -1
            boxes[p["int_medium"]] = (lo, hi)
            continue
        if p["type"] == "quad":
            n = np.cross(e1, e0)
            n /= np.linalg.norm(n)
            lines += ["[[shape]]", 'type = "rectangle"',
                      f"transform = {{ matrix = {matrix([e1 / 2, e0 / 2, n], c)} }}"]
            if "power" in p:
                area = float(np.linalg.norm(np.cross(e1, e0)))
                radiance = [x / (math.pi * area) for x in p["power"]]
                lines += ['material = "black"', f"emission = {radiance}"]
                gas = p.get("ext_medium")
                if gas:
                    lines += [f'interior = "{gas}"', f'exterior = "{gas}"']
            else:
                lines.append(f'material = "{p["bsdf"]}"')
        elif p["type"] == "cube":
            lines += ["[[shape]]", 'type = "box"', "min = [-0.5, -0.5, -0.5]", "max = [0.5, 0.5, 0.5]",
                      f'material = "{p["bsdf"]}"', f"transform = {{ matrix = {matrix(m[:, :3].T, c)} }}"]
            EXAMPLE.setdefault("cubes", []).append((len(lines), c))
        else:
            sys.exit(f"example: unexpected primitive {p['type']}")
    # Each cube has the gas of the box it stands in outside it.
    out = []
    for i, line in enumerate(lines):
        out.append(line)
    text = "\n".join(out)
    media = {m["name"]: m for m in scene["media"]}
    shapes = []
    for name, (lo, hi) in boxes.items():
        eps = 1e-3
        lo, hi = (lo + eps).tolist(), (hi - eps).tolist()
        med = media[name]
        sigma_t = med["sigma_s"] + med["sigma_a"]
        shapes += ["[[shape]]", 'type = "box"', f"min = {lo}", f"max = {hi}", f'interior = "{name}"',
                   "[[medium]]", f'name = "{name}"', f"albedo = {med['sigma_s'] / sigma_t!r}",
                   'framework = "optical-depth"',
                   "[medium.density]", 'type = "constant"', f"value = {sigma_t!r}",
                   "[medium.phase]", 'type = "isotropic"',
                   "[medium.transmittance]", toml_table(med["transmittance"])]
    # Cubes: find their box by centre and give them its gas outside.
    final = []
    for block in text.split("[[shape]]"):
        if 'type = "box"' in block and 'material = "' in block:
            m = [float(x) for x in block.split("matrix = [")[1].split("]")[0].split(",")]
            c = np.array([m[3], m[7], m[11]])
            for name, (lo, hi) in boxes.items():
                if (c >= lo).all() and (c <= hi).all():
                    block = block.rstrip("\n") + f'\nexterior = "{name}"\n'
        final.append(block)
    return "[[shape]]".join(final) + "\n" + "\n".join(shapes) + "\n"


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        channels = 3 if kind == b"PF" else 1
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4").reshape(h, w, channels)
    return data[::-1].astype(np.float64)  # PFM rows run bottom to top


def read_exr(path):
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64)
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], axis=-1)


CPU = {}  # output path -> CPU seconds (user + system) of the render that wrote it


def run(cmd, log, output):
    if REUSE and os.path.exists(output):
        CPU[output] = float("nan")
        return float("nan")
    t0 = time.time()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}; see {log}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU[output] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return time.time() - t0


def took(secs):
    return "reused" if math.isnan(secs) else f"{secs:.0f} s"


def compare(k, vk, t, vt):
    var = vk + vt
    valid = var > 0
    dark = ~valid & (k != t)
    if dark.any():
        print(f"    {int(dark.sum())} values differ where both variances are 0")
    z = np.zeros_like(k)
    z[valid] = (k[valid] - t[valid]) / np.sqrt(var[valid])
    m = int(valid.sum())
    p_each = 1.0 - (1.0 - ALPHA_FW) ** (1.0 / m)
    crit = statistics.NormalDist().inv_cdf(1.0 - p_each / 2.0)
    zmax = float(np.abs(z).max())
    ratio = k.mean() / t.mean()
    z_mean = (k.sum() - t.sum()) / math.sqrt(var.sum())
    ok = zmax < crit and not dark.any()
    return ok, zmax, crit, m, ratio, z_mean, z


def main():
    kiri, tungsten = sys.argv[1], sys.argv[2]
    work = os.path.abspath(sys.argv[3] if len(sys.argv) > 3 else "tungsten-crosscheck")
    os.makedirs(work, exist_ok=True)
    for name, medium in example_media(tungsten).items():
        if name in OPTICAL_DEPTH_CASES:
            CASES[name] = optical_depth_case(medium)
    if "example" in os.environ.get("XCHECK_CASES", ""):
        EXAMPLE["scene"] = load_example(tungsten)
        CASES["example"] = dict(tungsten="Tungsten's example scene", sigma_t=0.5, albedo=1.0,
                                kiri={"optical-depth": None}, expected={"optical-depth": True})
    default = ",".join(["exponential", "erlang2", "davis"] + OPTICAL_DEPTH_CASES)
    cases = os.environ.get("XCHECK_CASES", default).split(",")
    print(f"{RES}x{RES}, {SPP} spp, {THREADS} threads; work dir {work}")
    if any(CASES.get(case, {}).get("grid") for case in cases) and not REUSE:
        g = voxel_densities()
        write_vdb(os.path.join(work, "voxels.vdb"), g)
        write_half_voxel_vol(os.path.join(work, "voxels.vol"), g)
        print(f"voxel grid {VOXEL_N}³, mean density {g.mean():.3f}, max {g.max():.3f}, "
              f"{int((g == 0).sum())} empty voxels")
    results = []
    for case in cases:
        tpfm = os.path.join(work, f"tungsten-{case}.pfm")
        tjson = os.path.join(work, f"tungsten-{case}.json")
        with open(tjson, "w") as f:
            json.dump(example_tungsten_scene(tpfm) if case == "example" else tungsten_scene(case, tpfm), f, indent=1)
        secs = t_secs = run([tungsten, "-t", str(THREADS), "--seed", "7", tjson], tjson[:-5] + ".log", tpfm)
        t, vt = read_pfm(tpfm), read_pfm(tpfm[:-4] + "Variance.pfm")
        c = CASES[case]
        print(f"{case}: σ_t = {c['sigma_t']}, albedo {c['albedo']}, {c['tungsten']}; "
              f"tungsten {took(secs)}, image mean {t.mean():.5f}")
        for conv in c["kiri"]:
            if VARIANTS and conv not in VARIANTS:
                continue
            kexr = os.path.join(work, f"kiri-{case}-{conv}.exr")
            ktoml = kexr[:-4] + ".toml"
            with open(ktoml, "w") as f:
                f.write(example_kiri_scene(kexr) if case == "example" else kiri_scene(case, conv, kexr))
            secs = run([kiri, "render", ktoml, "--threads", str(THREADS), "--seed", "11", "--variance"],
                       ktoml[:-5] + ".log", kexr)
            k, vk = read_exr(kexr), read_exr(kexr[:-4] + ".variance.exr")
            ok, zmax, crit, m, ratio, z_mean, z = compare(k, vk, t, vt)
            z_sd = z[vk + vt > 0].std()
            expected = c["expected"][conv]
            verdict = "PASS" if ok else "FAIL"
            note = "" if ok == expected else "  <-- unexpected"
            print(f"  kiri {conv:<10} {took(secs):>6}  mean {k.mean():.5f}  ratio {ratio:.4f} (z {z_mean:+.1f})  "
                  f"z sd {z_sd:.2f}  max|z| {zmax:.2f} / crit {crit:.2f} over {m}  {verdict}{note}")
            if expected:
                # Equal spp and threads: the ratio of CPU times (user + system, the whole
                # process: less disturbed by other work on the machine than wall time) is the
                # ratio of samples per CPU second; the variance ratio is of the per-pixel
                # estimates' variances, averaged over the image.
                kc, tc = CPU[kexr], CPU[tpfm]
                n = SPP * RES * RES
                print(f"    speed: kiri {n / kc:,.0f} samples per CPU s, tungsten {n / tc:,.0f} "
                      f"({tc / kc:.2f}x; wall {t_secs / secs:.2f}x); "
                      f"variance kiri/tungsten {vk.mean() / vt.mean():.3f}")
            results.append((case, conv, ok, expected))
    bad = [r for r in results if r[2] != r[3]]
    print("all as expected" if not bad else f"UNEXPECTED: {bad}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
