"""Python spells every closed set as the CLI and scene files do."""

import re
import subprocess

import pytest

import kiri


def cli_values(kiri_bin, subcommand, flag):
    """The possible values `kiri SUBCOMMAND --help` lists for `--FLAG`."""
    text = subprocess.run([kiri_bin, subcommand, "--help"], check=True, capture_output=True, text=True).stdout
    block = text.split(f"--{flag} <", 1)[1].split("\n\n      --", 1)[0]
    return re.findall(r"^\s+- ([a-z0-9-]+):", block, flags=re.M)


@pytest.mark.parametrize(
    "key, subcommand, flag",
    [
        ("majorant", "render", "majorant"),
        ("integrator", "render", "integrator"),
        ("lookup", "sample-free-paths", "lookup"),
        ("first_flight", "sample-free-paths", "first-flight"),
    ],
)
def test_python_and_the_cli_list_the_same_names(kiri_bin, key, subcommand, flag):
    names = kiri.closed_sets()[key]
    assert names and names == cli_values(kiri_bin, subcommand, flag)


def test_every_name_is_accepted_where_the_scene_format_takes_it():
    sets = kiri.closed_sets()
    for m in sets["majorant"]:
        kiri.default_scene(res=(4, 4), majorant=m)
    for i in sets["integrator"]:
        kiri.render(kiri.default_scene(res=(4, 4)), spp=1, integrator=i, progress=False)
    medium = {"box_min": [0, 0, 0], "box_max": [1, 1, 1], "albedo": 0.5, "density": {"type": "constant", "value": 1.0}}
    for lookup in sets["lookup"]:
        for first in sets["first_flight"]:
            for framework in sets["framework"]:
                m = {**medium, "lookup": lookup, "framework": framework}
                if framework == "optical-depth":  # its family decides the first flight
                    m["transmittance"] = {"type": "erlang"}
                else:
                    m["first_flight"] = first
                kiri.sample_free_paths(m, 10)
    with pytest.raises(kiri.SceneError, match="expected one of"):
        kiri.default_scene(majorant="Auto")
