"""Reproduces the bias of Mitsuba 3.9.1's next-event estimation from medium points near an area
light (documented in tools/mitsuba_world_crosscheck.py), against an independent integral.

The scene: a homogeneous sphere of fog (σ_t = 2, albedo 0.9, isotropic; centre (0, 0.3, 0),
radius 0.65, an index-matched boundary) whose top is 0.048 below a black rectangle lamp facing
down (radiance 17 in red, half-extents 0.25 × 0.2 at y = 0.998), nothing else, seen by the
cornell-fog camera at 24×24 pixels. Single scattering only (Kiri `max_depth = 1`, Mitsuba
`max_depth = 2`), so the red channel's image has a closed form: along each camera ray,
∫ σ_t e^(−σ_t t) · albedo/(4π) · ∫_lamp L cos θ_l e^(−σ_t ℓ) / d² dA dt plus the lamp seen
through the fog, which this script integrates with numpy (uniform t in the sphere, uniform points
on the lamp, box-filtered pixels) — code that shares nothing with either renderer.

    python3 tools/mitsuba_medium_nee_bias.py target/release/kiri [work-dir] [--spp 2048]

Printed: the red channel's image mean and the mean of the row under the lamp (row 4) from the
integral, Kiri's volpath and analog walk, and Mitsuba's volpath with the medium's
`sample_emitters` true (its default) and false. Measured when written (2048 spp): integral
0.1366, Kiri 0.1371 (volpath) and 0.1367 (analog), Mitsuba 0.1290 with emitter sampling and
0.1365 without; row 4: 0.22 in all but Mitsuba's default, 0.08. Mitsuba's `volpathmis` and
`prbvolpath` (llvm_ad_rgb) give the default's 0.129 too; a point light in the lamp's place
agrees (tools/mitsuba_world_crosscheck.py has the scenes that do).
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_world_crosscheck as w  # noqa: E402  (the scene builders; sets scalar_rgb)

mi = w.mi
CENTRE, RADIUS, SIGMA_T, ALBEDO = np.array([0.0, 0.3, 0.0]), 0.65, 2.0, 0.9
LAMP_Y, LAMP_X, LAMP_Z, LE = 0.998, 0.25, 0.2, 17.0


def scene():
    w.BOX_MATERIALS["lamp"] = ("diffuse", [0.0, 0.0, 0.0])
    s = w.box_scene(shapes=[w.LAMP, {"type": "sphere", "interior": "fog", "center": CENTRE.tolist(),
                                     "radius": RADIUS}],
                    media={"fog": {"sigma_t": SIGMA_T, "albedo": [ALBEDO] * 3, "g": 0.0}})
    s["shapes"] = [x for x in s["shapes"] if x not in w.BOX_WALLS]
    return s


def integral(spp, rng):
    """The red channel by Monte Carlo integration of the single-scattering integral."""
    n, tan_half = w.SIZE, math.tan(math.radians(w.BOX_CAMERA["fov"]) / 2)
    o = np.array(w.BOX_CAMERA["origin"])
    img = np.zeros((n, n))
    for row in range(n):
        col = np.repeat(np.arange(n), spp)
        u, v = (col + rng.random(col.size)) / n, (row + rng.random(col.size)) / n
        d = np.stack([(2 * u - 1) * tan_half, (1 - 2 * v) * tan_half, -np.ones_like(u)], 1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        oc = o - CENTRE
        b, c = d @ oc, oc @ oc - RADIUS**2
        hit = b * b - c > 0
        root = np.sqrt(np.maximum(b * b - c, 0))
        t0, t1 = -b - root, -b + root
        # Single scattering: t uniform in the sphere, y uniform on the lamp.
        t = t0 + rng.random(col.size) * (t1 - t0)
        x = o + d * t[:, None]
        y = np.stack([(2 * rng.random(col.size) - 1) * LAMP_X, np.full(col.size, LAMP_Y),
                      (2 * rng.random(col.size) - 1) * LAMP_Z], 1)
        to = y - x
        dist = np.linalg.norm(to, axis=1)
        wi = to / dist[:, None]
        cos_l = np.maximum(0, wi[:, 1])  # the lamp faces −y
        xc = x - CENTRE
        bb, cc = np.einsum("ij,ij->i", wi, xc), np.einsum("ij,ij->i", xc, xc) - RADIUS**2
        inside = np.minimum(-bb + np.sqrt(np.maximum(bb * bb - cc, 0)), dist)
        area = 4 * LAMP_X * LAMP_Z
        single = ((t1 - t0) * SIGMA_T * np.exp(-SIGMA_T * (t - t0)) * ALBEDO / (4 * math.pi)
                  * LE * np.exp(-SIGMA_T * inside) * cos_l / dist**2 * area)
        radiance = np.where(hit, single, 0.0)
        # The lamp seen directly, through the fog where the ray crosses it.
        t_lamp = (LAMP_Y - o[1]) / d[:, 1]
        p = o + d * t_lamp[:, None]
        on_lamp = (d[:, 1] > 0) & (np.abs(p[:, 0]) <= LAMP_X) & (np.abs(p[:, 2]) <= LAMP_Z)
        fog = np.where(hit, np.clip(np.minimum(t1, t_lamp) - np.maximum(t0, 0), 0, None), 0)
        radiance += np.where(on_lamp, LE * np.exp(-SIGMA_T * fog), 0.0)
        img[row] = radiance.reshape(n, spp).mean(axis=1)
    return img


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("kiri", help="the kiri binary (target/release/kiri)")
    p.add_argument("work", nargs="?", help="work folder (default: a new temporary one)")
    p.add_argument("--spp", type=int, default=2048, help="samples per pixel (default 2048)")
    a = p.parse_args()
    kiri, spp = os.path.abspath(a.kiri), a.spp
    work = os.path.abspath(a.work or tempfile.mkdtemp(prefix="kiri-mitsuba-nee-"))
    os.makedirs(work, exist_ok=True)
    w.SPP = spp
    s = scene()
    results = {"integral (numpy)": integral(spp, np.random.default_rng(1))}
    for integrator in ["volpath", "analog"]:
        out = os.path.join(work, f"kiri-{integrator}.exr")
        path = os.path.join(work, "scene.toml")
        with open(path, "w") as f:
            f.write(w.kiri_toml(s, out).replace("max_depth = 1000", "max_depth = 1"))
        run = subprocess.run([kiri, "render", path, "--integrator", integrator, "--quiet"],
                             capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"kiri failed on {path} (status {run.returncode}):\n{run.stderr}")
        results[f"kiri {integrator}"] = np.array(mi.Bitmap(out))[..., 0]
    for sample_emitters in [True, False]:
        d = w.mitsuba_dict(s)
        d["integrator"]["max_depth"] = 2
        d["sensor"]["sampler"]["sample_count"] = spp
        for shape in d.values():
            if isinstance(shape, dict) and "interior" in shape:
                shape["interior"]["sample_emitters"] = sample_emitters
        results[f"mitsuba volpath, sample_emitters {str(sample_emitters).lower()}"] = np.array(
            mi.render(mi.load_dict(d), seed=3))[..., 0]
    print(f"red channel, {w.SIZE}x{w.SIZE} pixels, {spp} samples per pixel; single scattering")
    for name, img in results.items():
        print(f"  {name:42s} image mean {img.mean():.4f}   row 4 (under the lamp) mean {img[4].mean():.3f}")


if __name__ == "__main__":
    main()
