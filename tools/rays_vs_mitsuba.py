#!/usr/bin/env python3
"""Closest-hit throughput of Kiri's surface BVH against Embree (through Mitsuba 3) on the same
mesh and the same rays.

The script writes a subdivided, noise-displaced icosphere (binary little-endian PLY) and
incoherent rays (origins uniform in the mesh's bounds, uniform directions; float32 N x 6 .npy),
both made here with numpy, then

* runs `kiri bench-rays --mesh FILE.ply --rays FILE.npy` (single thread and all cores),
* loads the PLY into Mitsuba 3 and traces the rays with `scene.ray_intersect_preliminary`
  (closest hit: t and primitive) and `scene.ray_intersect` (plus the surface interaction) on
  the same number of threads (`dr.set_thread_count`; the cores Embree kept busy are printed),

alternating the two in several rounds, and prints the median rays/s of both, their ratio per
round, and how well the hit distances agree. Mitsuba is built with
Embree (`mi.MI_ENABLE_EMBREE`): its CPU variants, `scalar_rgb` (one ray per call) and
`llvm_ad_rgb` (wavefronts of rays, traced in packets on Dr.Jit's thread pool), both trace with
Embree; `llvm_ad_rgb` is the one that measures Embree rather than Python's call overhead.

Usage: python3 tools/rays_vs_mitsuba.py [--levels 8] [--rays 1000000] [--rounds 3] [--kiri PATH]
Needs: pip install numpy mitsuba==3.9.1, and for llvm_ad_rgb an LLVM >= 16 shared library
(Debian: apt-get install libllvm19; found automatically, or set DRJIT_LIBLLVM_PATH).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def icosphere(levels):
    """Vertices (V x 3 float64) and triangles (F x 3 int64) of the subdivided icosahedron."""
    g = (1.0 + 5.0 ** 0.5) / 2.0
    v = np.array(
        [[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
         [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    for _ in range(levels):
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        edges = np.concatenate([np.stack([a, b], 1), np.stack([b, c], 1), np.stack([c, a], 1)])
        edges.sort(axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        mid = (v[unique[:, 0]] + v[unique[:, 1]]) * 0.5
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        base = len(v)
        v = np.concatenate([v, mid])
        n = len(f)
        ab, bc, ca = (inverse[:n] + base, inverse[n:2 * n] + base, inverse[2 * n:] + base)
        f = np.concatenate([
            np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
            np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    return v, f


def displace(v, seed):
    """Radial displacement by octaves of random plane waves (relative amplitude ~0.1)."""
    rng = np.random.default_rng(seed)
    bump = np.zeros(len(v))
    for k in range(24):
        octave = k // 4
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        phase = rng.uniform(0, 2 * np.pi)
        bump += 0.05 * 0.5 ** octave * np.sin(v @ (d * 3.0 * 2 ** octave) + phase)
    return v * (1.0 + bump)[:, None]


def write_ply(path, v, f):
    """Binary little-endian PLY: float x y z, faces as uchar count + int indices."""
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    face = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face["n"] = 3
    face["i"] = f
    with open(path, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(v.astype("<f4").tobytes())
        out.write(face.tobytes())


def make_rays(lo, hi, n, seed):
    """float32 N x 6: origins uniform in [lo, hi], directions uniform on the sphere."""
    rng = np.random.default_rng(seed)
    o = lo + (hi - lo) * rng.uniform(size=(n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = np.concatenate([o, d], axis=1).astype(np.float32)
    # Renormalize in float32 (Kiri's rays carry unit directions).
    rays[:, 3:] /= np.linalg.norm(rays[:, 3:], axis=1, keepdims=True)
    return rays


def run_kiri(kiri, ply, npy, threads, t_out):
    cmd = [kiri, "bench-rays", "--mesh", ply, "--rays", npy, "--threads", str(threads), "--repeats", "3",
           "--write-t", t_out]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    print("  " + out.strip().replace("\n", "\n  "))
    line = next(l for l in out.splitlines() if l.startswith("trace:"))
    return float(line.split(":")[2].split("Mrays/s")[0]) * 1e6


def pick_llvm():
    """Dr.Jit needs LLVM >= 16 (older ones fail with "Cannot select ... fminimum"): point it at
    the newest system libLLVM unless DRJIT_LIBLLVM_PATH says otherwise (Debian: apt-get
    install libllvm19)."""
    if "DRJIT_LIBLLVM_PATH" in os.environ:
        return
    import glob
    import re
    found = []
    for path in glob.glob("/usr/lib/*/libLLVM*.so*") + glob.glob("/usr/lib/llvm-*/lib/libLLVM*.so*"):
        m = re.search(r"libLLVM[-.]?(?:so\.)?(\d+)", os.path.basename(path))
        if m and int(m.group(1)) >= 16:
            found.append((int(m.group(1)), path))
    if found:
        os.environ["DRJIT_LIBLLVM_PATH"] = max(found)[1]


def load_llvm_scene(ply):
    """The PLY in a Mitsuba 3 scene of the `llvm_ad_rgb` variant, and its load + Embree build time."""
    pick_llvm()
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    t0 = time.perf_counter()
    scene = mi.load_dict({"type": "scene", "mesh": {"type": "ply", "filename": ply}})
    return scene, time.perf_counter() - t0


def mitsuba_llvm(scene, rays, threads, preliminary, repeats=3):
    """Rays/s of the fastest of `repeats` passes on `threads` of Dr.Jit's pool (which runs the
    Embree calls), the process CPU time per wall second of that pass (how many cores Embree kept
    busy: at most `threads`), and the hit distances."""
    import drjit as dr
    import mitsuba as mi
    dr.set_thread_count(threads)
    best, cores, t = float("inf"), 0.0, None
    for i in range(repeats + 1):  # the first pass also compiles the kernel
        ray = mi.Ray3f(mi.Point3f(rays[:, 0], rays[:, 1], rays[:, 2]),
                       mi.Vector3f(rays[:, 3], rays[:, 4], rays[:, 5]))
        dr.eval(ray)
        dr.sync_thread()
        cpu0, start = time.process_time(), time.perf_counter()
        si = scene.ray_intersect_preliminary(ray) if preliminary else scene.ray_intersect(ray)
        dr.eval(si.t)
        dr.sync_thread()
        elapsed = time.perf_counter() - start
        if i > 0 and elapsed < best:
            best, cores = elapsed, (time.process_time() - cpu0) / elapsed
        t = np.array(si.t)
    return len(rays) / best, cores, t


def mitsuba_scalar(ply, rays, n):
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    scene = mi.load_dict({"type": "scene", "mesh": {"type": "ply", "filename": ply}})
    start = time.perf_counter()
    for r in rays[:n]:
        scene.ray_intersect_preliminary(mi.Ray3f(mi.Point3f(*r[:3]), mi.Vector3f(*r[3:])))
    return n / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", type=int, default=8, help="icosphere subdivisions (8: 1.3 M triangles)")
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--kiri", default=os.environ.get("KIRI", "target/release/kiri"))
    ap.add_argument("--dir", default=None, help="where to write the mesh and rays (default: a temp dir)")
    ap.add_argument("--variant", choices=["llvm", "scalar", "both"], default="both")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds of Kiri and Embree")
    args = ap.parse_args()

    work = args.dir or tempfile.mkdtemp(prefix="kiri-rays-")
    ply, npy = os.path.join(work, "mesh.ply"), os.path.join(work, "rays.npy")
    v, f = icosphere(args.levels)
    v = displace(v, 7)
    write_ply(ply, v, f)
    v32 = v.astype(np.float32)
    rays = make_rays(v32.min(axis=0), v32.max(axis=0), args.rays, args.seed)
    np.save(npy, rays)
    cores = os.cpu_count() or 1
    print(f"mesh {len(f)} triangles, {args.rays} rays, {cores} cores; files in {work}")

    # Rounds alternate the two renderers at each thread count, so that a change in the machine's
    # load hits both alike; medians are reported.
    results = {}
    kiri_t = None
    scene = None
    if args.variant in ("llvm", "both"):
        scene, build = load_llvm_scene(ply)
        print(f"mitsuba llvm_ad_rgb: scene load + Embree build {build:.2f} s")
    for r in range(args.rounds):
        for threads in [1, cores]:
            print(f"round {r + 1}, kiri, {threads} thread(s):")
            t_out = os.path.join(work, f"kiri_t_{threads}.npy")
            results.setdefault(("kiri", threads), []).append(run_kiri(args.kiri, ply, npy, threads, t_out))
            if kiri_t is None:
                kiri_t = np.load(t_out)
            if scene is None:
                continue
            for prelim in [True, False] if r == 0 else [True]:
                rate, busy, t = mitsuba_llvm(scene, rays, threads, prelim)
                name = "ray_intersect_preliminary" if prelim else "ray_intersect"
                results.setdefault(("embree " + name, threads), []).append(rate)
                print(f"round {r + 1}, mitsuba llvm_ad_rgb {name}, {threads} thread(s): {rate / 1e6:.3f} Mrays/s"
                      f" ({busy:.2f} cores busy)")
                if prelim and threads == 1 and r == 0:
                    t[~np.isfinite(t)] = np.inf
                    both = np.isfinite(t) & np.isfinite(kiri_t)
                    agree = np.abs(t[both] - kiri_t[both]) <= 1e-4 * np.maximum(1.0, t[both])
                    print(f"  hits: kiri {np.isfinite(kiri_t).sum()}, embree {np.isfinite(t).sum()},"
                          f" both {both.sum()}, t within 1e-4: {agree.mean() * 100:.3f}%")
    if args.variant in ("scalar", "both"):
        n = min(args.rays, 20_000)
        rate = mitsuba_scalar(ply, rays, n)
        print(f"mitsuba scalar_rgb ray_intersect_preliminary, one Python call per ray ({n} rays):"
              f" {rate / 1e6:.4f} Mrays/s (dominated by the Python call)")

    print(f"\nsummary (Mrays/s, median of {args.rounds} rounds):")
    for (name, threads), rates in results.items():
        print(f"  {name:34s} {threads} thread(s): {np.median(rates) / 1e6:8.3f}"
              f"  (rounds: {', '.join(f'{x / 1e6:.3f}' for x in rates)})")
    for threads in [1, cores]:
        e = results.get(("embree ray_intersect_preliminary", threads))
        if e:
            k = results[("kiri", threads)]
            ratios = [a / b for a, b in zip(k, e)]
            print(f"  kiri / embree, {threads} thread(s): {np.median(ratios):.2f}"
                  f" (per round: {', '.join(f'{x:.2f}' for x in ratios)})")

if __name__ == "__main__":
    sys.exit(main())
