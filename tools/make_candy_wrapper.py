#!/usr/bin/env python3
"""Writes CandyWrapper.gltf: a skinned cylinder that twists, bends and stretches at its middle.

Run: python3 tools/make_candy_wrapper.py   (writes tests/assets/CandyWrapper.gltf; no third-party packages)

The classic test of skinning methods: linear blending collapses a twisted joint's vertices
towards the axis (the "candy wrapper"), dual quaternions keep the radius.

- a cylinder of radius 0.1 along +Y from 0 to 1: 17 rings of 12 vertices, radial normals;
- two joints, `base` at the origin and its child `tip` at y = 0.5, with inverse bind matrices;
  each vertex weighs the tip by a smoothstep of its height over 0.25..0.75, the base by the rest
  (rings at y = 0.5 take half of each);
- three LINEAR clips driving the tip: `Twist` about +Y to 170 degrees, `Bend` about +Z to 90
  degrees, and `Stretch`, a non-uniform scale (1.5, 1, 0.75) with a 60-degree twist, which needs
  the scale part of dual-quaternion skinning.
"""
import base64
import json
import math
import os
import struct

RINGS = 17
SIDES = 12
RADIUS = 0.1


def quat_axis(axis, degrees):
    h = math.radians(degrees) / 2
    s = math.sin(h)
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(h)]


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", "CandyWrapper.gltf")
    data = bytearray()
    views, accessors = [], []

    def add(blob, count, type_, component, **extra):
        while len(data) % 4:
            data.append(0)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(blob)})
        data.extend(blob)
        accessors.append(dict({"bufferView": len(views) - 1, "componentType": component, "count": count, "type": type_}, **extra))
        return len(accessors) - 1

    positions, normals, joints, weights = [], [], [], []
    for ring in range(RINGS):
        y = ring / (RINGS - 1)
        u = min(max((y - 0.25) / 0.5, 0.0), 1.0)
        tip = u * u * (3 - 2 * u)
        for side in range(SIDES):
            a = 2 * math.pi * side / SIDES
            c, s = math.cos(a), math.sin(a)
            positions.append((RADIUS * c, y, RADIUS * s))
            normals.append((c, 0.0, s))
            if tip == 0.0:
                joints.append((0, 0, 0, 0))
                weights.append((1.0, 0.0, 0.0, 0.0))
            elif tip == 1.0:
                joints.append((1, 0, 0, 0))
                weights.append((1.0, 0.0, 0.0, 0.0))
            else:
                joints.append((0, 1, 0, 0))
                weights.append((1.0 - tip, tip, 0.0, 0.0))
    count = len(positions)
    lo = [min(p[i] for p in positions) for i in range(3)]
    hi = [max(p[i] for p in positions) for i in range(3)]
    attributes = {
        "POSITION": add(b"".join(struct.pack("<3f", *p) for p in positions), count, "VEC3", 5126, min=lo, max=hi),
        "NORMAL": add(b"".join(struct.pack("<3f", *n) for n in normals), count, "VEC3", 5126),
        "JOINTS_0": add(b"".join(struct.pack("<4B", *j) for j in joints), count, "VEC4", 5121),
        "WEIGHTS_0": add(b"".join(struct.pack("<4f", *w) for w in weights), count, "VEC4", 5126),
    }
    indices = []
    for ring in range(RINGS - 1):
        for side in range(SIDES):
            a = ring * SIDES + side
            b = ring * SIDES + (side + 1) % SIDES
            c, d = a + SIDES, b + SIDES
            indices += [a, c, b, b, c, d]
    index_accessor = add(b"".join(struct.pack("<H", i) for i in indices), len(indices), "SCALAR", 5123)
    ibm = b"".join(struct.pack("<16f", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -y, 0, 1) for y in (0.0, 0.5))
    ibm_accessor = add(ibm, 2, "MAT4", 5126)
    times = add(struct.pack("<3f", 0.0, 0.5, 1.0), 3, "SCALAR", 5126, min=[0.0], max=[1.0])

    def track(values, type_):
        flat = [x for v in values for x in v]
        return add(struct.pack(f"<{len(flat)}f", *flat), len(values), type_, 5126)

    twist = track([quat_axis((0, 1, 0), d) for d in (0, 85, 170)], "VEC4")
    bend = track([quat_axis((0, 0, 1), d) for d in (0, 45, 90)], "VEC4")
    stretch_turn = track([quat_axis((0, 1, 0), d) for d in (0, 30, 60)], "VEC4")
    stretch_scale = track([(1, 1, 1), (1.25, 1, 0.875), (1.5, 1, 0.75)], "VEC3")

    def clip(name, channels):
        return {
            "name": name,
            "samplers": [{"input": times, "output": o, "interpolation": "LINEAR"} for o, _ in channels],
            "channels": [{"sampler": i, "target": {"node": 2, "path": p}} for i, (_, p) in enumerate(channels)],
        }

    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_candy_wrapper.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "cylinder", "mesh": 0, "skin": 0},
            {"name": "base", "children": [2]},
            {"name": "tip", "translation": [0.0, 0.5, 0.0]},
        ],
        "meshes": [{"name": "cylinder", "primitives": [{"attributes": attributes, "indices": index_accessor}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": ibm_accessor, "skeleton": 1}],
        "animations": [
            clip("Twist", [(twist, "rotation")]),
            clip("Bend", [(bend, "rotation")]),
            clip("Stretch", [(stretch_turn, "rotation"), (stretch_scale, "scale")]),
        ],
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
