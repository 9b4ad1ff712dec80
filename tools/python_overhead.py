"""Paths per second of `kiri.render` from Python against `kiri render`, in paired runs.

    python3 tools/python_overhead.py target/release/kiri [--rounds 7] [--spp 64] [--res 256x256]

Each round renders the built-in default scene once through the CLI (its summary line's
paths/s) and once through the Python package (`info["counters"]["paths_per_second"]`), in
alternating order; both measure the sampling loop alone (scene building excluded). Prints
each pair and the median ratio Python / CLI.
"""

import argparse
import re
import statistics
import subprocess
import tempfile

import kiri

parser = argparse.ArgumentParser()
parser.add_argument("kiri_bin")
parser.add_argument("--rounds", type=int, default=7)
parser.add_argument("--spp", type=int, default=64)
parser.add_argument("--res", default="256x256")
args = parser.parse_args()
w, h = (int(v) for v in args.res.split("x"))


def cli() -> float:
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [args.kiri_bin, "render", "--spp", str(args.spp), "--res", args.res, "--quiet", "-o", f"{d}/a.exr"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    return float(re.search(r"paths/s=(\d+)", out).group(1))


scene = kiri.default_scene(res=(w, h))


def python() -> float:
    _, info = kiri.render(scene, spp=args.spp, info=True, progress=False)
    return info["counters"]["paths_per_second"]


ratios = []
for r in range(args.rounds):
    a, b = (cli(), python()) if r % 2 == 0 else tuple(reversed((python(), cli())))
    ratios.append(b / a)
    print(f"round {r}: cli {a:,.0f} paths/s, python {b:,.0f} paths/s, ratio {b / a:.4f}")
print(f"median ratio python / cli: {statistics.median(ratios):.4f} (min {min(ratios):.4f}, max {max(ratios):.4f})")
