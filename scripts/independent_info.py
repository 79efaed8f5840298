#!/usr/bin/env python3
"""Independent mesh counter to cross-check `owtbuild info` (owt::inspect).

Written separately from the C++ code (python3 + numpy only; on Debian: apt-get install
python3-numpy). Reads an OBJ production folder (or its metadata.xml), a ContextCapture 3MX export (the .3mx
layer or its folder: the leaf nodes' OpenCTM RAW/MG1 geometry, decoded with Python's lzma
module), one .obj, or an ASCII / binary PLY, and prints JSON with the counts defined in include/owt/diagnose.hpp, on vertex
indices as stored (no welding):

  vertices, faces             v lines / PLY vertices; triangles after fan triangulation
  boundary_edges              edges used by exactly 1 face
  nonmanifold_edges           edges used by 3 or more faces
  inconsistent_edges          2-face edges traversed in the same direction by both faces
  degenerate_faces            repeated vertex index or exactly collinear corners (exact rationals)
  duplicate_faces             same vertex set (sorted index triple) as an earlier face
  components                  faces connected through shared vertices
  largest_component_faces, unreferenced_vertices, area_m2

Faces with a repeated vertex index contribute no edges (as in owt::inspect). A production's
tiles are concatenated in sorted tile-folder order, the finest level of detail of each tile.

usage: independent_info.py <production folder | metadata.xml | 3MX folder | file.3mx | file.obj | file.ply>
"""
import json
import lzma
import os
import re
import struct
import sys
from fractions import Fraction

import numpy as np


# ---------------------------------------------------------------- readers
def read_obj(path):
    """Returns (positions Nx3 float64, triangles Mx3 int64) of one OBJ (fan triangulation)."""
    pos, tris = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("v "):
                p = line.split()
                pos.append((float(p[1]), float(p[2]), float(p[3])))
            elif line.startswith("f "):
                nv = len(pos)
                idx = []
                for tok in line.split()[1:]:
                    if tok.startswith("#"):
                        break
                    i = int(tok.split("/")[0])
                    idx.append(i - 1 if i > 0 else nv + i)
                for k in range(1, len(idx) - 1):
                    tris.append((idx[0], idx[k], idx[k + 1]))
    return (np.array(pos, dtype=np.float64).reshape(-1, 3), np.array(tris, dtype=np.int64).reshape(-1, 3))


def lod_level(stem):
    m = re.search(r"_L([0-9]+)(_[0-9]+)?$", stem)
    return int(m.group(1)) if m else -1


def read_production(path):
    root = path if os.path.isdir(path) else os.path.dirname(os.path.abspath(path))
    data = os.path.join(root, "Data")
    pos_all, tri_all, offset = [], [], 0
    for tile in sorted(d for d in os.listdir(data) if d.startswith("Tile_") and os.path.isdir(os.path.join(data, d))):
        objs = [f for f in os.listdir(os.path.join(data, tile)) if f.endswith(".obj")]
        if not objs:
            continue
        finest = max(lod_level(f[:-4]) for f in objs)
        for f in sorted(os.path.join(data, tile, f) for f in objs if lod_level(f[:-4]) == finest):
            p, t = read_obj(f)
            pos_all.append(p)
            tri_all.append(t + offset)
            offset += len(p)
    return np.concatenate(pos_all), np.concatenate(tri_all)


PLY_TYPES = {
    "char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
    "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
    "float": "f", "float32": "f", "double": "d", "float64": "d",
}


def read_ply(path):
    with open(path, "rb") as f:
        blob = f.read()
    end = blob.find(b"end_header")
    header = blob[:end].decode("ascii", errors="replace").splitlines()
    body_start = blob.index(b"\n", end) + 1
    fmt, elements = None, []
    for line in header:
        w = line.split()
        if not w:
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "element":
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property":
            if w[1] == "list":
                elements[-1][2].append((w[4], "list", PLY_TYPES[w[2]], PLY_TYPES[w[3]]))
            else:
                elements[-1][2].append((w[2], "scalar", PLY_TYPES[w[1]], None))
    pos, tris = None, []
    if fmt == "ascii":
        tokens = blob[body_start:].split()
        it = 0
        for name, count, props in elements:
            if name == "vertex":
                xyz = [i for i, p in enumerate(props) if p[0] in ("x", "y", "z")]
                pos = np.zeros((count, 3))
            for r in range(count):
                vals = {}
                for p in props:
                    if p[1] == "list":
                        n = int(tokens[it]); it += 1
                        vals[p[0]] = [tokens[it + k] for k in range(n)]; it += n
                    else:
                        vals[p[0]] = tokens[it]; it += 1
                if name == "vertex":
                    pos[r] = (float(vals["x"]), float(vals["y"]), float(vals["z"]))
                elif name == "face":
                    idx = [int(v) for v in vals.get("vertex_indices", vals.get("vertex_index", []))]
                    for k in range(1, len(idx) - 1):
                        tris.append((idx[0], idx[k], idx[k + 1]))
    else:
        bo = "<" if fmt == "binary_little_endian" else ">"
        off = body_start
        for name, count, props in elements:
            if name == "vertex" and all(p[1] == "scalar" for p in props):
                dt = np.dtype([(p[0], bo + p[2]) for p in props])
                arr = np.frombuffer(blob, dtype=dt, count=count, offset=off)
                off += dt.itemsize * count
                pos = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
                continue
            if name == "vertex":
                pos = np.zeros((count, 3))
            for r in range(count):
                vals = {}
                for p in props:
                    if p[1] == "list":
                        (n,) = struct.unpack_from(bo + p[2], blob, off); off += struct.calcsize(p[2])
                        vals[p[0]] = struct.unpack_from(bo + str(n) + p[3], blob, off); off += n * struct.calcsize(p[3])
                    else:
                        (vals[p[0]],) = struct.unpack_from(bo + p[2], blob, off); off += struct.calcsize(p[2])
                if name == "vertex":
                    pos[r] = (vals["x"], vals["y"], vals["z"])
                elif name == "face":
                    idx = vals.get("vertex_indices", vals.get("vertex_index", ()))
                    for k in range(1, len(idx) - 1):
                        tris.append((idx[0], idx[k], idx[k + 1]))
    return pos, np.array(tris, dtype=np.int64).reshape(-1, 3)


# ---------------------------------------------------------------- 3MX (ContextCapture)
def find_3mx_layer(path):
    """The .3mx layer file: the path itself, or the one *.3mx in the folder or its Scene/."""
    if not os.path.isdir(path):
        return path if path.lower().endswith(".3mx") else None
    for d in (path, os.path.join(path, "Scene")):
        if os.path.isdir(d):
            found = [os.path.join(d, f) for f in os.listdir(d) if f.lower().endswith(".3mx")]
            if found:
                return found[0]
    return None


def ctm_unpack(blob, off, count, size):
    """An OpenCTM MG1 packed array at blob[off:]: uint32 packed size, 5 LZMA property bytes, LZMA
    data; decoded, the 4 * count * size bytes hold the integers' bytes in planes, most significant
    first, each plane component-major. Returns (uint32 array count x size, next offset)."""
    (packed,) = struct.unpack_from("<I", blob, off)
    props = blob[off + 4:off + 9]
    data = blob[off + 9:off + 9 + packed]
    n = 4 * count * size
    # The .lzma ("alone") container is exactly the 5 property bytes + the 64-bit decoded size.
    raw = lzma.decompress(props + struct.pack("<Q", n) + data, format=lzma.FORMAT_ALONE)
    if len(raw) != n:
        raise ValueError("LZMA block decodes to %d bytes, expected %d" % (len(raw), n))
    planes = np.frombuffer(raw, dtype=np.uint8).reshape(4, size, count).astype(np.uint32)
    value = (planes[0] << 24) | (planes[1] << 16) | (planes[2] << 8) | planes[3]
    return value.T.copy(), off + 9 + packed


def ctm_string(blob, off):
    (n,) = struct.unpack_from("<I", blob, off)
    return off + 4 + n


def read_ctm(blob):
    """(positions Vx3 float64, triangles Tx3 int64) of one OpenCTM buffer (RAW or MG1)."""
    magic, version, method, nv, nt, nuv, nattr, flags = struct.unpack_from("<4sI4s5I", blob, 0)
    if magic != b"OCTM" or version != 5:
        raise ValueError("not an OpenCTM v5 buffer")
    off = ctm_string(blob, 32)
    if method == b"RAW\0":
        assert blob[off:off + 4] == b"INDX"
        tri = np.frombuffer(blob, dtype="<u4", count=3 * nt, offset=off + 4).reshape(nt, 3)
        off += 4 + 12 * nt
        assert blob[off:off + 4] == b"VERT"
        pos = np.frombuffer(blob, dtype="<f4", count=3 * nv, offset=off + 4).reshape(nv, 3)
    elif method == b"MG1\0":
        assert blob[off:off + 4] == b"INDX"
        d, off = ctm_unpack(blob, off + 4, nt, 3)
        d = d.astype(np.int64)
        # Undo the index deltas: first index is a running sum; the third is relative to the
        # first; the second relative to the previous second while the first index repeats, else
        # to the first.
        first = np.cumsum(d[:, 0]) % (1 << 32)
        third = (d[:, 2] + first) % (1 << 32)
        idx = np.arange(nt)
        starts = np.ones(nt, dtype=bool)
        starts[1:] = first[1:] != first[:-1]
        run_start = np.maximum.accumulate(np.where(starts, idx, 0))
        c = np.cumsum(d[:, 1])
        c_before = np.concatenate([[0], c[:-1]])
        second = (first[run_start] + c - c_before[run_start]) % (1 << 32)
        tri = np.stack([first, second, third], axis=1)
        assert blob[off:off + 4] == b"VERT"
        v, off = ctm_unpack(blob, off + 4, 3 * nv, 1)
        pos = v.reshape(-1).view(np.float32).reshape(nv, 3)
    else:
        raise SystemExit("OpenCTM method %r is not implemented here" % method)
    return pos.astype(np.float64), tri.astype(np.int64)


def read_3mx(path):
    """The leaves' geometry of a 3MX export: nodes without children, their geometryBuffer
    resources; node files that are named but absent are skipped, as the reader does."""
    layer = find_3mx_layer(path)
    with open(layer, "r", encoding="utf-8") as f:
        scene = json.load(f)
    mesh = [l for l in scene["layers"] if l.get("type") == "meshPyramid"][0]
    todo = [os.path.normpath(os.path.join(os.path.dirname(layer), mesh["root"]))]
    seen = set()
    pos_all, tri_all, offset = [], [], 0
    while todo:
        f = todo.pop()
        if not os.path.exists(f) or os.path.realpath(f) in seen:
            continue
        seen.add(os.path.realpath(f))
        with open(f, "rb") as fh:
            blob = fh.read()
        assert blob[:5] == b"3MXBO"
        (hsize,) = struct.unpack_from("<I", blob, 5)
        header = json.loads(blob[9:9 + hsize].decode("utf-8"))
        buffers, at = {}, 9 + hsize
        for r in header.get("resources", []):
            if r["type"] in ("geometryBuffer", "textureBuffer"):
                buffers[r["id"]] = (r, blob[at:at + r["size"]])
                at += r["size"]
        for node in header["nodes"]:
            if node.get("children"):
                todo.extend(os.path.normpath(os.path.join(os.path.dirname(f), c)) for c in node["children"])
                continue
            for rid in node.get("resources", []):
                r, data = buffers[rid]
                if r["type"] != "geometryBuffer":
                    continue
                p, t = read_ctm(data)
                pos_all.append(p)
                tri_all.append(t + offset)
                offset += len(p)
    return np.concatenate(pos_all), np.concatenate(tri_all)


def has_obj_tiles(folder):
    data = os.path.join(folder, "Data")
    return os.path.isdir(data) and any(
        d.startswith("Tile_") and os.path.isdir(os.path.join(data, d)) and
        any(f.endswith(".obj") for f in os.listdir(os.path.join(data, d))) for d in os.listdir(data))


def read_any(path):
    folder = path if os.path.isdir(path) else os.path.dirname(os.path.abspath(path))
    if path.lower().endswith(".3mx") or (find_3mx_layer(folder) and not has_obj_tiles(folder)):
        return read_3mx(path if path.lower().endswith(".3mx") else folder)
    if os.path.isdir(path) or os.path.basename(path) == "metadata.xml":
        return read_production(path)
    if path.lower().endswith(".obj"):
        return read_obj(path)
    if path.lower().endswith(".ply"):
        return read_ply(path)
    raise SystemExit(f"{path}: unsupported input (expected production folder, 3MX export, .obj or .ply)")


# ---------------------------------------------------------------- counts
def exactly_collinear(a, b, c):
    a = [Fraction(float(v)) for v in a]
    b = [Fraction(float(v)) for v in b]
    c = [Fraction(float(v)) for v in c]
    u = [b[i] - a[i] for i in range(3)]
    w = [c[i] - a[i] for i in range(3)]
    return (u[1] * w[2] - u[2] * w[1] == 0 and u[2] * w[0] - u[0] * w[2] == 0 and u[0] * w[1] - u[1] * w[0] == 0)


def count(pos, tri):
    V, F = len(pos), len(tri)
    out = {"vertices": int(V), "faces": int(F)}
    distinct = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])

    # degenerate: repeated index, or exactly collinear; floats decide the clear cases, exact
    # rationals the rest (|cross| below a generous rounding bound).
    p0, p1, p2 = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    cr = np.cross(p1 - p0, p2 - p0)
    crn = np.abs(cr).max(axis=1)
    scale = np.maximum(np.abs(p1 - p0).max(axis=1), np.abs(p2 - p0).max(axis=1))
    mag = np.abs(np.stack([p0, p1, p2])).max(axis=(0, 2)) if F else np.zeros(0)
    unsure = distinct & (crn <= 1e-9 * scale * scale + 1e-12 * mag * scale)
    collinear = np.zeros(F, dtype=bool)
    for f in np.nonzero(unsure)[0]:
        collinear[f] = exactly_collinear(p0[f], p1[f], p2[f])
    degenerate = ~distinct | collinear
    out["degenerate_faces"] = int(degenerate.sum())
    area = 0.5 * np.sqrt((cr * cr).sum(axis=1))
    out["area_m2"] = float(area[~degenerate].sum())

    st = np.sort(tri, axis=1)
    out["duplicate_faces"] = int(F - len(np.unique(st, axis=0))) if F else 0

    t = tri[distinct]
    a = t.reshape(-1)
    b = t[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * np.int64(V) + hi
    fwd = (a < b).astype(np.int64)
    order = np.argsort(key, kind="stable")
    ks, fs = key[order], fwd[order]
    uniq, start, cnt = np.unique(ks, return_index=True, return_counts=True)
    out["boundary_edges"] = int((cnt == 1).sum())
    out["nonmanifold_edges"] = int((cnt >= 3).sum())
    two = start[cnt == 2]
    out["inconsistent_edges"] = int((fs[two] == fs[two + 1]).sum())

    # components: union-find over vertices, every face joins its 3 vertices
    parent = list(range(V))

    def find(x):
        root = x
        while parent[root] != root:
            root = parent[root]
        while parent[x] != root:
            parent[x], x = root, parent[x]
        return root

    # unique vertex pairs are enough to connect
    pairs = np.unique(np.concatenate([tri[:, [0, 1]], tri[:, [0, 2]]]), axis=0) if F else np.zeros((0, 2), int)
    for u, v in pairs.tolist():
        ru, rv = find(u), find(v)
        if ru != rv:
            parent[max(ru, rv)] = min(ru, rv)
    roots = np.array([find(int(v)) for v in tri[:, 0]], dtype=np.int64) if F else np.zeros(0, np.int64)
    ur, rc = np.unique(roots, return_counts=True)
    out["components"] = int(len(ur))
    out["largest_component_faces"] = int(rc.max()) if len(rc) else 0
    used = np.zeros(V, dtype=bool)
    used[tri.reshape(-1)] = True
    out["unreferenced_vertices"] = int(V - used.sum())
    return out


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    pos, tri = read_any(sys.argv[1])
    if len(tri) and (tri.min() < 0 or tri.max() >= len(pos)):
        print(f"{sys.argv[1]}: vertex index out of range", file=sys.stderr)
        return 1
    print(json.dumps(count(pos, tri), indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
