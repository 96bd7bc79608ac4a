#!/usr/bin/env python3
"""Writes ManyInfluences.gltf: a skinned ribbon whose every vertex has sixteen influences.

Run: python3 tools/make_many_influences.py   (writes tests/assets/ManyInfluences.gltf; no third-party packages)
     python3 tools/make_many_influences.py --columns 625 --sets 2 -o ribbon_8.gltf
         (10,000 vertices with eight influences each: what docs/PERFORMANCE.md times)

- sixteen joints in a chain up +Y, 0.25 apart, with inverse bind matrices;
- a ribbon of 16 rows of 2 vertices (--columns), each vertex weighted to all sixteen joints
  (falling off with distance from its row), in four JOINTS_n/WEIGHTS_n sets of float weights,
  so an importer must read every set and keep the strongest eight (--sets S weights each vertex
  to the 4 S joints nearest its row instead);
- one LINEAR clip bending every joint about +Z, so the skinned pose is not the bind pose.
"""
import argparse
import base64
import json
import math
import os
import struct

JOINTS = 16
SPACING = 0.25
SETS = 4


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--columns", type=int, default=2, help="vertices across each of the 16 rows (default 2)")
    ap.add_argument("--sets", type=int, default=SETS, choices=range(1, SETS + 1), help="JOINTS_n/WEIGHTS_n sets (default 4)")
    ap.add_argument("-o", "--output", help="output .gltf (default tests/assets/ManyInfluences.gltf)")
    args = ap.parse_args()
    out = args.output or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", "ManyInfluences.gltf")
    columns, sets = args.columns, args.sets
    xs = (-0.1, 0.1) if columns == 2 else [-0.1 + 0.2 * c / (columns - 1) for c in range(columns)]
    data = bytearray()
    views, accessors = [], []

    def add(blob, count, type_, component, **extra):
        while len(data) % 4:
            data.append(0)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(blob)})
        data.extend(blob)
        accessors.append(dict({"bufferView": len(views) - 1, "componentType": component, "count": count, "type": type_}, **extra))
        return len(accessors) - 1

    positions, joint_sets, weight_sets = [], [[] for _ in range(sets)], [[] for _ in range(sets)]
    for row in range(JOINTS):
        # The 4 × sets consecutive joints nearest the row (all sixteen for four sets).
        first = min(max(row - 2 * sets, 0), JOINTS - 4 * sets)
        for x in xs:
            y = row * SPACING
            positions.append((x, y, 0.0))
            raw = [math.exp(-0.5 * (abs(j - row) / 2.0) ** 2) for j in range(first, first + 4 * sets)]
            total = sum(raw)
            for s in range(sets):
                joint_sets[s].append([first + 4 * s + k for k in range(4)])
                weight_sets[s].append([raw[4 * s + k] / total for k in range(4)])
    count = len(positions)
    lo = [min(p[i] for p in positions) for i in range(3)]
    hi = [max(p[i] for p in positions) for i in range(3)]
    attributes = {"POSITION": add(b"".join(struct.pack("<3f", *p) for p in positions), count, "VEC3", 5126, min=lo, max=hi)}
    for s in range(sets):
        attributes[f"JOINTS_{s}"] = add(b"".join(struct.pack("<4B", *j) for j in joint_sets[s]), count, "VEC4", 5121)
        attributes[f"WEIGHTS_{s}"] = add(b"".join(struct.pack("<4f", *w) for w in weight_sets[s]), count, "VEC4", 5126)
    indices = []
    for row in range(JOINTS - 1):
        for col in range(columns - 1):
            a = row * columns + col
            b, c, d = a + 1, a + columns, a + columns + 1
            indices += [a, b, c, c, b, d]
    wide = count > 65535
    index_accessor = add(b"".join(struct.pack("<I" if wide else "<H", i) for i in indices), len(indices), "SCALAR", 5125 if wide else 5123)
    # Joint j sits at y = j * SPACING in the bind pose: its inverse bind is a translation down.
    ibm = b"".join(struct.pack("<16f", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -j * SPACING, 0, 1) for j in range(JOINTS))
    ibm_accessor = add(ibm, JOINTS, "MAT4", 5126)
    times = add(struct.pack("<3f", 0.0, 0.5, 1.0), 3, "SCALAR", 5126, min=[0.0], max=[1.0])
    rotations = []
    for angle in (0.0, 12.0, -6.0):
        h = math.radians(angle) / 2
        rotations.append(struct.pack("<4f", 0.0, 0.0, math.sin(h), math.cos(h)))
    rotation_accessor = add(b"".join(rotations), 3, "VEC4", 5126)

    # Node 0 carries the mesh; nodes 1..16 are the chain, each the child of the one before.
    nodes = [{"name": "ribbon", "mesh": 0, "skin": 0}]
    for j in range(JOINTS):
        node = {"name": f"joint_{j:02}", "translation": [0.0, 0.0 if j == 0 else SPACING, 0.0]}
        if j + 1 < JOINTS:
            node["children"] = [j + 2]
        nodes.append(node)
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_many_influences.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": nodes,
        "meshes": [{"name": "ribbon", "primitives": [{"attributes": attributes, "indices": index_accessor}]}],
        "skins": [{"joints": list(range(1, JOINTS + 1)), "inverseBindMatrices": ibm_accessor, "skeleton": 1}],
        "animations": [{
            "name": "Bend",
            "samplers": [{"input": times, "output": rotation_accessor, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": j + 1, "path": "rotation"}} for j in range(JOINTS)],
        }],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(data)).decode()}],
    }
    with open(out, "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")
    print(os.path.normpath(out))


if __name__ == "__main__":
    main()
