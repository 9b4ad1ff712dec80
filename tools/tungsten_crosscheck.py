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


CASES = {
    # name: (Tungsten transmittance, Kiri model table, Kiri density τ)
    "exponential": ({"type": "exponential"}, 'type = "exponential"', SIGMA_T),
    "erlang2": ({"type": "erlang", "rate": ERLANG_RATE}, 'type = "gamma2"', ERLANG_RATE * SIGMA_T),
    "davis": ({"type": "davis", "alpha": DAVIS_ALPHA}, f'type = "davis"\na = {DAVIS_ALPHA + 1.0}',
              SIGMA_T * (DAVIS_ALPHA + 1.0) / DAVIS_ALPHA),
}


def tungsten_scene(case, out_pfm):
    transmittance = CASES[case][0]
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
    return {
        "media": [{
            "name": "gas", "type": "homogeneous", "density": 1.0,
            "sigma_s": ALBEDO * SIGMA_T, "sigma_a": (1.0 - ALBEDO) * SIGMA_T,
            "phase_function": {"type": "isotropic"}, "transmittance": transmittance,
            "max_bounces": 1024,
        }],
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


def kiri_scene(case, first_flight, out_exr):
    _, model, tau = CASES[case]
    lines = [
        "[render]", f"spp = {SPP}", "max_depth = 1000", "russian_roulette = false", f'output = "{out_exr}"',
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
              "[[medium]]", 'name = "gas"', f"albedo = {ALBEDO}", f'first_flight = "{first_flight}"',
              "[medium.density]", 'type = "constant"', f"value = {tau!r}",
              "[medium.phase]", 'type = "isotropic"',
              "[medium.model]", model]
    return "\n".join(lines) + "\n"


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


def run(cmd, log, output):
    if REUSE and os.path.exists(output):
        return float("nan")
    t0 = time.time()
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}; see {log}")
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
    cases = os.environ.get("XCHECK_CASES", "exponential,erlang2,davis").split(",")
    print(f"{RES}x{RES}, {SPP} spp, {THREADS} threads, σ_t = {SIGMA_T}, albedo {ALBEDO}; work dir {work}")
    results = []
    for case in cases:
        tpfm = os.path.join(work, f"tungsten-{case}.pfm")
        tjson = os.path.join(work, f"tungsten-{case}.json")
        with open(tjson, "w") as f:
            json.dump(tungsten_scene(case, tpfm), f, indent=1)
        secs = run([tungsten, "-t", str(THREADS), "--seed", "7", tjson], tjson[:-5] + ".log", tpfm)
        t, vt = read_pfm(tpfm), read_pfm(tpfm[:-4] + "Variance.pfm")
        print(f"{case}: tungsten {took(secs)}, image mean {t.mean():.5f}")
        conventions = ["reciprocal"] if case == "exponential" else ["reciprocal", "entry", "origin"]
        for conv in conventions:
            kexr = os.path.join(work, f"kiri-{case}-{conv}.exr")
            ktoml = kexr[:-4] + ".toml"
            with open(ktoml, "w") as f:
                f.write(kiri_scene(case, conv, kexr))
            secs = run([kiri, "render", ktoml, "--threads", str(THREADS), "--seed", "11", "--variance"],
                       ktoml[:-5] + ".log", kexr)
            k, vk = read_exr(kexr), read_exr(kexr[:-4] + ".variance.exr")
            ok, zmax, crit, m, ratio, z_mean, z = compare(k, vk, t, vt)
            z_sd = z[vk + vt > 0].std()
            expected = conv == "reciprocal"
            verdict = "PASS" if ok else "FAIL"
            note = "" if ok == expected else "  <-- unexpected"
            print(f"  kiri {conv:<10} {took(secs):>6}  mean {k.mean():.5f}  ratio {ratio:.4f} (z {z_mean:+.1f})  "
                  f"z sd {z_sd:.2f}  max|z| {zmax:.2f} / crit {crit:.2f} over {m}  {verdict}{note}")
            results.append((case, conv, ok, expected))
    bad = [r for r in results if r[2] != r[3]]
    print("all as expected" if not bad else f"UNEXPECTED: {bad}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
