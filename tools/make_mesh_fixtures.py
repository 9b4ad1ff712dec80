"""Writes the mesh fixtures under tests/data/meshes/ with reference implementations, so that
Kiri's OBJ and PLY readers are tested on files they did not write, and expected.toml beside
them: what each group of files holds, as the reference readers read it back.

    python3 -m venv /tmp/meshvenv
    /tmp/meshvenv/bin/pip install numpy==2.4.6 scipy==1.17.1 plyfile==1.1.5 trimesh==5.2.5 mitsuba==3.9.1
    /tmp/meshvenv/bin/python tools/make_mesh_fixtures.py

Three groups; within a group every file holds the same mesh (same vertex order, same
triangles after fan triangulation of the polygons), so Kiri must read them all identically:

- cube: a 3 x 1 x 3 box with split vertices (24: one normal and one uv set per face), six
  quads. cube.obj is written as text by this script (no PyPI package writes OBJ quads with
  groups): an object, three groups, a material, comments, a line and a point, v/vt/vn corners.
  The PLY files come from plyfile (ASCII; binary little endian with s/t uvs and uint
  vertex_index; binary big endian with double positions, texture_u/texture_v and short counts)
  and from Mitsuba 3's Mesh.write_ply (the triangulated box).
- dodecahedron: 20 shared vertices, 12 pentagons, no normals or uvs, closed. OBJ as text;
  PLY from plyfile in the three encodings, one with extra vertex properties (colours, a
  confidence) and an extra element (edges) that the reader must skip.
- icosphere: trimesh's icosphere(subdivisions=2) with its vertex normals, written by trimesh
  (OBJ, binary and ASCII PLY) and by Mitsuba 3.

Vertices are renumbered, before anything is written, in the order their first face corner
appears: the order in which tobj (one index per vertex) numbers an OBJ's vertices.

Every file is read back by a reference reader (plyfile for PLY, a plain parse for OBJ) and
checked to hold exactly the float32 values intended; the triangle count Mitsuba 3 reads from
each file is recorded too.
"""
import os
import sys

import mitsuba as mi
import numpy as np
import plyfile
import trimesh

mi.set_variant("scalar_rgb")
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "meshes")
os.makedirs(OUT, exist_ok=True)


def f32(x):
    """The shortest decimal that reads back as this float32."""
    return np.format_float_positional(np.float32(x), unique=True, trim="-")


def renumber(faces, *per_vertex):
    """Vertices in order of their first face corner; arrays per vertex permuted alike."""
    order, seen = [], {}
    for face in faces:
        for v in face:
            if v not in seen:
                seen[v] = len(order)
                order.append(v)
    assert len(order) == len(per_vertex[0]), "every vertex is used"
    faces = [[seen[v] for v in face] for face in faces]
    return [faces] + [None if a is None else np.asarray(a)[order] for a in per_vertex]


def fan(faces):
    return [[f[0], f[k], f[k + 1]] for f in faces for k in range(1, len(f) - 1)]


# Geometry


def cube():
    lo, hi = np.array([-1.0, -0.5, 0.0]), np.array([2.0, 0.5, 3.0])
    corners = np.array([[(lo, hi)[(i >> a) & 1][a] for a in range(3)] for i in range(8)], np.float32)
    faces, normals, corner_ids = [], [], []
    for axis in range(3):
        for side in (0, 1):
            ids = [i for i in range(8) if (i >> axis) & 1 == side]
            n = np.zeros(3)
            n[axis] = 1.0 if side else -1.0
            centre = corners[ids].mean(axis=0)
            # Counter-clockwise seen from outside: sort by angle around the outward normal.
            u = np.eye(3)[(axis + 1) % 3]
            w = np.cross(n, u)
            ids.sort(key=lambda i: np.arctan2((corners[i] - centre) @ w, (corners[i] - centre) @ u))
            corner_ids.append(ids)
            normals.append(n)
    # Expanded: one vertex per face corner.
    positions, vnormals, uvs, quads = [], [], [], []
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    for k, ids in enumerate(corner_ids):
        quads.append(list(range(4 * k, 4 * k + 4)))
        for c, i in enumerate(ids):
            positions.append(corners[i])
            vnormals.append(normals[k])
            uvs.append((square[c][0] * 0.5 + 0.25 * (k % 2), square[c][1]))
    return dict(
        corners=corners,
        corner_ids=corner_ids,
        face_normals=np.array(normals, np.float32),
        positions=np.array(positions, np.float32),
        normals=np.array(vnormals, np.float32),
        uvs=np.array(uvs, np.float32),
        faces=quads,
    )


def dodecahedron():
    phi = (1 + 5**0.5) / 2
    v = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    for a in (-1 / phi, 1 / phi):
        for b in (-phi, phi):
            v += [(0, a, b), (a, b, 0), (b, 0, a)]
    v = np.array(v, np.float64)
    # Face normals point at the vertices of the dual icosahedron, (0, ±φ, ±1) and cyclic.
    dirs = []
    for a in (-phi, phi):
        for b in (-1, 1):
            dirs += [(0, a, b), (a, b, 0), (b, 0, a)]
    faces = []
    for d in np.array(dirs):
        d = d / np.linalg.norm(d)
        dots = v @ d
        ids = [i for i in range(len(v)) if dots[i] > dots.max() - 1e-9]
        assert len(ids) == 5
        centre = v[ids].mean(axis=0)
        u = v[ids[0]] - centre
        u /= np.linalg.norm(u)
        w = np.cross(d, u)
        ids.sort(key=lambda i: np.arctan2((v[i] - centre) @ w, (v[i] - centre) @ u))
        faces.append(ids)
    (faces, positions) = renumber(faces, v.astype(np.float32))
    return dict(positions=positions, normals=None, uvs=None, faces=faces)


def icosphere():
    m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    faces = [list(map(int, f)) for f in m.faces]
    normals = m.vertex_normals / np.linalg.norm(m.vertex_normals, axis=1)[:, None]
    # Components within 1e-6 of 0 (trimesh's rounding residue) become 0, so that trimesh's
    # fixed-point OBJ writer (12 decimals) keeps every value exactly.
    flush = lambda a: np.where(np.abs(a) < 1e-6, 0.0, a).astype(np.float32)
    faces, positions, normals = renumber(faces, flush(m.vertices), flush(normals))
    return dict(positions=positions, normals=normals, uvs=None, faces=faces)


# Writers


def write_obj_cube(path, c):
    """Shared positions, uvs and normals, v/vt/vn corners, in an object with three groups."""
    square = sorted({tuple(map(float, t)) for t in c["uvs"]})
    lines = ["# A 3 x 1 x 3 box: one object, three groups, quads (tools/make_mesh_fixtures.py)",
             "mtllib box.mtl", "o box"]
    lines += ["v " + " ".join(f32(x) for x in p) for p in c["corners"]]
    lines += ["vt " + " ".join(f32(x) for x in t) for t in square]
    lines += ["vn " + " ".join(f32(x) for x in n) for n in c["face_normals"]]
    lines += ["l 1 2", "p 3"]
    groups = {0: "g sides_x", 2: "g sides_y\nusemtl grey\ns off", 4: "g caps"}
    for k, ids in enumerate(c["corner_ids"]):
        if k in groups:
            lines.append(groups[k])
        corners = []
        for j, i in enumerate(ids):
            t = square.index(tuple(map(float, c["uvs"][4 * k + j]))) + 1
            corners.append(f"{i + 1}/{t}/{k + 1}")
        lines.append("f " + " ".join(corners))
    write_text(path, lines)


def write_obj_plain(path, m):
    lines = ["# written by tools/make_mesh_fixtures.py"]
    lines += ["v " + " ".join(f32(x) for x in p) for p in m["positions"]]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in m["faces"]]
    write_text(path, lines)


def write_text(path, lines):
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


def write_plyfile(path, m, text, byte_order, pos_type="f4", uv_names=("u", "v"), index_name="vertex_indices",
                  len_type="u1", index_type="i4", extras=False):
    fields = [("x", pos_type), ("y", pos_type), ("z", pos_type)]
    if m["normals"] is not None:
        fields += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
    if m["uvs"] is not None:
        fields += [(uv_names[0], "f4"), (uv_names[1], "f4")]
    if extras:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1"), ("confidence", "f4")]
    vertex = np.empty(len(m["positions"]), dtype=fields)
    for a, name in enumerate("xyz"):
        vertex[name] = m["positions"][:, a]
    if m["normals"] is not None:
        for a, name in enumerate(("nx", "ny", "nz")):
            vertex[name] = m["normals"][:, a]
    if m["uvs"] is not None:
        vertex[uv_names[0]], vertex[uv_names[1]] = m["uvs"][:, 0], m["uvs"][:, 1]
    if extras:
        vertex["red"], vertex["green"], vertex["blue"] = 200, 100, 50
        vertex["confidence"] = np.linspace(0, 1, len(vertex))
    face = np.empty(len(m["faces"]), dtype=[(index_name, object)])
    face[index_name] = [np.array(f, dtype=index_type) for f in m["faces"]]
    elements = [
        plyfile.PlyElement.describe(vertex, "vertex"),
        plyfile.PlyElement.describe(face, "face", val_types={index_name: index_type}, len_types={index_name: len_type}),
    ]
    if extras:
        edges = sorted({tuple(sorted((f[k], f[(k + 1) % len(f)]))) for f in m["faces"] for k in range(len(f))})
        edge = np.array(edges, dtype=[("vertex1", "i4"), ("vertex2", "i4")])
        elements.append(plyfile.PlyElement.describe(edge, "edge"))
    plyfile.PlyData(elements, text=text, byte_order=byte_order,
                    comments=["written by plyfile for tools/make_mesh_fixtures.py"]).write(path)


def write_mitsuba(path, m):
    tris = fan(m["faces"])
    has_n, has_uv = m["normals"] is not None, m["uvs"] is not None
    mesh = mi.Mesh("fixture", len(m["positions"]), len(tris), has_vertex_normals=has_n, has_vertex_texcoords=has_uv)
    params = mi.traverse(mesh)
    params["vertex_positions"] = m["positions"].ravel().tolist()
    params["faces"] = np.array(tris, np.uint32).ravel().tolist()
    if has_n:
        params["vertex_normals"] = m["normals"].ravel().tolist()
    if has_uv:
        params["vertex_texcoords"] = m["uvs"].ravel().tolist()
    params.update()
    mesh.write_ply(path)


def write_trimesh(path, m, file_type, encoding=None):
    mesh = trimesh.Trimesh(vertices=m["positions"].astype(np.float64), faces=np.array(m["faces"]),
                           vertex_normals=m["normals"].astype(np.float64), process=False)
    if file_type == "obj":
        data = trimesh.exchange.obj.export_obj(mesh, include_normals=True, digits=12)
        with open(path, "w", newline="\n") as f:
            f.write(data)
    else:
        data = trimesh.exchange.ply.export_ply(mesh, encoding=encoding, vertex_normal=True)
        with open(path, "wb") as f:
            f.write(data)


# Reference read-back


def read_back_ply(path):
    d = plyfile.PlyData.read(path)
    v = d["vertex"].data
    names = v.dtype.names
    positions = np.stack([v[a].astype(np.float32) for a in "xyz"], axis=1)
    normals = np.stack([v[a].astype(np.float32) for a in ("nx", "ny", "nz")], axis=1) if "nx" in names else None
    uvs = None
    for u, t in (("u", "v"), ("s", "t"), ("texture_u", "texture_v")):
        if u in names:
            uvs = np.stack([v[u].astype(np.float32), v[t].astype(np.float32)], axis=1)
    f = d["face"].data
    key = "vertex_indices" if "vertex_indices" in f.dtype.names else "vertex_index"
    faces = [list(map(int, x)) for x in f[key]]
    return dict(positions=positions, normals=normals, uvs=uvs, faces=fan(faces))


def read_back_obj(path):
    """A plain OBJ parse with one index per distinct (v, vt, vn) corner, numbered as first met."""
    v, vt, vn, key_of, positions, normals, uvs, tris = [], [], [], {}, [], [], [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append([np.float32(x) for x in w[1:4]])
        elif w[0] == "vt":
            vt.append([np.float32(x) for x in w[1:3]])
        elif w[0] == "vn":
            vn.append([np.float32(x) for x in w[1:4]])
        elif w[0] == "f":
            ids = []
            for corner in w[1:]:
                parts = (corner.split("/") + ["", ""])[:3]
                key = tuple(int(p) - 1 if p else -1 for p in parts)
                if key not in key_of:
                    key_of[key] = len(positions)
                    positions.append(v[key[0]])
                    if key[1] >= 0:
                        uvs.append(vt[key[1]])
                    if key[2] >= 0:
                        normals.append(vn[key[2]])
                ids.append(key_of[key])
            tris += fan([ids])
    return dict(positions=np.array(positions, np.float32), normals=np.array(normals, np.float32) if normals else None,
                uvs=np.array(uvs, np.float32) if uvs else None, faces=tris)


def same(a, b):
    for k in ("positions", "normals", "uvs"):
        if (a[k] is None) != (b[k] is None):
            return False
        if a[k] is not None and not np.array_equal(a[k], b[k]):
            return False
    return a["faces"] == b["faces"]


def mitsuba_faces(path):
    kind = "obj" if path.endswith(".obj") else "ply"
    try:
        return int(mi.load_dict({"type": kind, "filename": path}).face_count())
    except Exception as e:  # Mitsuba 3 reads triangles and quads only
        print(f"  mitsuba cannot read {os.path.basename(path)}: {str(e).splitlines()[0][:100]}")
        return None


# Expected values


def toml_float(x):
    s = f32(x)
    return s if "." in s or "e" in s else s + ".0"


def toml_array(a):
    return "[" + ", ".join(toml_float(x) for x in a) + "]"


def expected_entry(name, files, m, volume, closed):
    tris = fan(m["faces"])
    out = [f"[[mesh]]", f'name = "{name}"', "files = [" + ", ".join(f'"{f}"' for f in files) + "]",
           f"vertices = {len(m['positions'])}", f"triangles = {len(tris)}",
           f"normals = {str(m['normals'] is not None).lower()}", f"uvs = {str(m['uvs'] is not None).lower()}",
           f"closed = {str(closed).lower()}", f"volume = {volume!r}"]
    faces = {f: mitsuba_faces(os.path.join(OUT, f)) for f in files}
    out.append("mitsuba_faces = { " + ", ".join(f'"{f}" = {n}' for f, n in faces.items() if n is not None) + " }")
    n = len(m["positions"])
    for i in sorted({0, 1, n // 2, n - 1}):
        out += ["", "[[mesh.vertex]]", f"index = {i}", f"position = {toml_array(m['positions'][i])}"]
        if m["normals"] is not None:
            out.append(f"normal = {toml_array(m['normals'][i])}")
        if m["uvs"] is not None:
            out.append(f"uv = {toml_array(m['uvs'][i])}")
    for i in sorted({0, len(tris) // 2, len(tris) - 1}):
        out += ["", "[[mesh.triangle]]", f"index = {i}", f"indices = {tris[i]}"]
    return "\n".join(out)


def main():
    entries = []
    c = cube()
    cube_files = {
        "cube.obj": lambda p: write_obj_cube(p, c),
        "cube_ascii.ply": lambda p: write_plyfile(p, c, True, "="),
        "cube_le.ply": lambda p: write_plyfile(p, c, False, "<", uv_names=("s", "t"), index_name="vertex_index",
                                               index_type="u4"),
        "cube_be.ply": lambda p: write_plyfile(p, c, False, ">", pos_type="f8", uv_names=("texture_u", "texture_v"),
                                               len_type="i2", index_type="u2"),
        "cube_mitsuba.ply": lambda p: write_mitsuba(p, c),
    }
    d = dodecahedron()
    dodeca_files = {
        "dodecahedron.obj": lambda p: write_obj_plain(p, d),
        "dodecahedron_ascii.ply": lambda p: write_plyfile(p, d, True, "="),
        "dodecahedron_le.ply": lambda p: write_plyfile(p, d, False, "<", pos_type="f8", index_type="u4", extras=True),
        "dodecahedron_be.ply": lambda p: write_plyfile(p, d, False, ">", len_type="u4", index_type="i4"),
    }
    s = icosphere()
    ico_files = {
        "icosphere_trimesh.obj": lambda p: write_trimesh(p, s, "obj"),
        "icosphere_trimesh_le.ply": lambda p: write_trimesh(p, s, "ply", "binary"),
        "icosphere_trimesh_ascii.ply": lambda p: write_trimesh(p, s, "ply", "ascii"),
        "icosphere_mitsuba.ply": lambda p: write_mitsuba(p, s),
    }
    for name, m, files in (("cube", c, cube_files), ("dodecahedron", d, dodeca_files), ("icosphere", s, ico_files)):
        want = dict(positions=m["positions"], normals=m["normals"], uvs=m["uvs"], faces=fan(m["faces"]))
        for f, write in files.items():
            path = os.path.join(OUT, f)
            write(path)
            got = read_back_obj(path) if f.endswith(".obj") else read_back_ply(path)
            if not same(got, want):
                sys.exit(f"{f} does not read back as written")
            print(f"wrote {f}: {len(got['positions'])} vertices, {len(got['faces'])} triangles")
        tm = trimesh.Trimesh(vertices=m["positions"].astype(np.float64), faces=np.array(fan(m["faces"])), process=False)
        tm.merge_vertices()  # closedness by position, as Kiri judges it
        closed = bool(tm.is_watertight and tm.is_winding_consistent)
        entries.append(expected_entry(name, list(files), m, float(tm.volume), closed))
    header = ("# Written by tools/make_mesh_fixtures.py: per group, the files that hold one mesh, its counts, "
              "sample vertices and\n# triangles (after fan triangulation), closedness and volume as trimesh "
              "computes them, and the triangle\n# count Mitsuba 3 reads from each file it can read.\n\n")
    with open(os.path.join(OUT, "expected.toml"), "w", newline="\n") as f:
        f.write(header + "\n\n".join(entries) + "\n")
    print("wrote expected.toml")


if __name__ == "__main__":
    main()
