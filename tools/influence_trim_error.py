#!/usr/bin/env python3
"""Measures what keeping each vertex's strongest eight influences costs in accuracy.

Run: python3 tools/influence_trim_error.py [FILE.gltf]   (default tests/assets/ManyInfluences.gltf)

Reads a file made by tools/make_many_influences.py (a chain of joints along +Y, one LINEAR
rotation clip about +Z, float weights in any number of sets), evaluates its skinned vertices at
every key with every influence and with the strongest eight renormalised (what marrow's
importer keeps), and prints the largest distance between the two, absolute and relative to the
model's size. Plain Python 3, independent of marrow's code.
"""
import base64
import json
import math
import os
import struct
import sys


def read(gltf, buffer, index):
    a = gltf["accessors"][index]
    view = gltf["bufferViews"][a["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
    fmt = {5126: "f", 5121: "B", 5123: "H"}[a["componentType"]]
    size = struct.calcsize(fmt)
    start = view["byteOffset"] + a.get("byteOffset", 0)
    stride = view.get("byteStride", size * width)
    return [struct.unpack_from(f"<{width}{fmt}", buffer, start + i * stride) for i in range(a["count"])]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def rotation_z(q):
    x, y, z, w = q
    angle = 2 * math.atan2(z, w)
    c, s = math.cos(angle), math.sin(angle)
    return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", "ManyInfluences.gltf")
    gltf = json.load(open(path))
    buffer = base64.b64decode(gltf["buffers"][0]["uri"].split(",", 1)[1])
    prim = gltf["meshes"][0]["primitives"][0]
    positions = read(gltf, buffer, prim["attributes"]["POSITION"])
    sets = sum(1 for k in prim["attributes"] if k.startswith("JOINTS_"))
    influences = [[] for _ in positions]
    for s in range(sets):
        joints = read(gltf, buffer, prim["attributes"][f"JOINTS_{s}"])
        weights = read(gltf, buffer, prim["attributes"][f"WEIGHTS_{s}"])
        for v in range(len(positions)):
            influences[v] += [(j, w) for j, w in zip(joints[v], weights[v]) if w > 0]
    skin = gltf["skins"][0]
    ibms = [[[m[c * 4 + r] for c in range(4)] for r in range(4)] for m in read(gltf, buffer, skin["inverseBindMatrices"])]
    joint_nodes = skin["joints"]
    sampler = gltf["animations"][0]["samplers"][0]
    times = [t[0] for t in read(gltf, buffer, sampler["input"])]
    keys = read(gltf, buffer, sampler["output"])
    size = math.dist([min(p[i] for p in positions) for i in range(3)], [max(p[i] for p in positions) for i in range(3)])
    worst = 0.0
    for k, t in enumerate(times):
        world = []
        for j, node in enumerate(joint_nodes):
            local = [[1, 0, 0, 0], [0, 1, 0, gltf["nodes"][node]["translation"][1]], [0, 0, 1, 0], [0, 0, 0, 1]]
            local = matmul(local, rotation_z(keys[k]))
            world.append(local if j == 0 else matmul(world[j - 1], local))
        palette = [matmul(world[j], ibms[j]) for j in range(len(joint_nodes))]

        def skinned(v, chosen):
            total = sum(w for _, w in chosen)
            p = list(positions[v]) + [1.0]
            return [sum(w / total * sum(palette[j][r][c] * p[c] for c in range(4)) for j, w in chosen) for r in range(3)]

        for v in range(len(positions)):
            strongest = sorted(influences[v], key=lambda jw: -jw[1])[:8]
            worst = max(worst, math.dist(skinned(v, influences[v]), skinned(v, strongest)))
    print(f"{os.path.basename(path)}: {len(positions)} vertices, up to {max(len(i) for i in influences)} influences; "
          f"strongest eight against every influence at {len(times)} keys: largest distance {worst:.3g} "
          f"({worst / size:.2e} of the model's size {size:.3g})")


if __name__ == "__main__":
    main()
