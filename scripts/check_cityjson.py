#!/usr/bin/env python3
"""Structural check of owtbuild's buildings.city.json (CityJSON 2.0, LoD 2.2 Solids).

Checks: type/version, transform, referenceSystem form, every Building's geometry is a Solid of
LoD 2.2 whose boundary indices are in range, whose shell is closed and consistently oriented
(every directed edge once, its reverse once), with a semantic surface (RoofSurface, WallSurface,
GroundSurface) per face, and positive volume. Exit code 1 with one line per problem.
usage: check_cityjson.py buildings.city.json
"""
import json
import sys


def main(path):
    problems = []
    cj = json.load(open(path))
    if cj.get("type") != "CityJSON" or cj.get("version") != "2.0":
        problems.append("not CityJSON 2.0")
    tr = cj.get("transform", {})
    if len(tr.get("scale", [])) != 3 or len(tr.get("translate", [])) != 3:
        problems.append("transform missing")
    rs = cj.get("metadata", {}).get("referenceSystem")
    if rs is not None and not rs.startswith("https://www.opengis.net/def/crs/EPSG/0/"):
        problems.append("referenceSystem not an OGC EPSG URL: %s" % rs)
    verts = cj.get("vertices", [])
    sx, sy, sz = tr.get("scale", [1, 1, 1])
    solids = 0
    for oid, obj in cj.get("CityObjects", {}).items():
        if obj.get("type") != "Building":
            continue
        for g in obj.get("geometry", []):
            if g.get("type") != "Solid" or str(g.get("lod")) != "2.2":
                problems.append("%s: geometry is not an LoD 2.2 Solid" % oid)
                continue
            solids += 1
            shell = g["boundaries"][0]
            sem = g.get("semantics", {})
            values = sem.get("values", [[]])[0]
            types = [s.get("type") for s in sem.get("surfaces", [])]
            if len(values) != len(shell):
                problems.append("%s: %d faces but %d semantic values" % (oid, len(shell), len(values)))
            for t in types:
                if t not in ("RoofSurface", "WallSurface", "GroundSurface"):
                    problems.append("%s: unexpected semantic %s" % (oid, t))
            edges = {}
            vol = 0.0
            for face in shell:
                ring = face[0]
                for i in ring:
                    if not (0 <= i < len(verts)):
                        problems.append("%s: vertex index %d out of range" % (oid, i))
                        return problems
                for k in range(len(ring)):
                    e = (ring[k], ring[(k + 1) % len(ring)])
                    edges[e] = edges.get(e, 0) + 1
                # Volume by the divergence theorem on a fan of the ring.
                p = [(verts[i][0] * sx, verts[i][1] * sy, verts[i][2] * sz) for i in ring]
                for k in range(1, len(p) - 1):
                    a, b, c = p[0], p[k], p[k + 1]
                    vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                            a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0
            for (a, b), n in edges.items():
                if n != 1 or edges.get((b, a), 0) != 1:
                    problems.append("%s: shell not closed/consistently oriented at edge %d-%d" % (oid, a, b))
                    break
            if vol <= 0:
                problems.append("%s: non-positive volume %.3f" % (oid, vol))
    if solids == 0:
        problems.append("no Building Solid")
    return problems


if __name__ == "__main__":
    probs = main(sys.argv[1])
    for p in probs:
        print("%s: %s" % (sys.argv[1], p))
    if not probs:
        print("%s: ok" % sys.argv[1])
    sys.exit(1 if probs else 0)
