#!/usr/bin/env python3
"""Writes Tentacle.gltf: a small skinned glTF that exercises what the sample models do not.

Run: python3 tools/make_tentacle.py   (writes tests/assets/Tentacle.gltf; no third-party packages)

- node indices out of hierarchy order (children listed before their parents);
- a `matrix` root node; the skinned mesh node has its own translation and scale, which glTF
  says must be ignored;
- UNSIGNED_BYTE joints and normalized UNSIGNED_BYTE weights, and a sparse POSITION accessor;
- one clip whose channels use four different timelines: CUBICSPLINE rotation, LINEAR rotation
  through a wide angle and a sign flip (short-path slerp), rotation keys stored as normalized
  SHORT, STEP translation, CUBICSPLINE translation and LINEAR non-uniform scale.
"""
import base64
import json
import math
import os
import struct


def quat_axis_angle(axis, angle):
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(angle / 2) / n
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2)]


def mat_trs(t, q, s):
    x, y, z, w = q
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0, 0, 0, 1]]


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def mat_inverse_rigid(m):
    r = [[m[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(r[i][k] * m[k][3] for k in range(3)) for i in range(3)]
    return [r[0] + [t[0]], r[1] + [t[1]], r[2] + [t[2]], [0, 0, 0, 1]]


def column_major(m):
    return [m[r][c] for c in range(4) for r in range(4)]


def apply(m, p):
    return [sum(m[i][k] * p[k] for k in range(3)) + m[i][3] for i in range(3)]


class Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def view(self, raw):
        while len(self.data) % 4:
            self.data.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)})
        self.data += raw
        return len(self.views) - 1

    def accessor(self, fmt, rows, type_, component, normalized=False, minmax=False, sparse=None):
        flat = [x for row in rows for x in (row if isinstance(row, (list, tuple)) else [row])]
        acc = {"componentType": component, "count": len(rows), "type": type_}
        if rows:
            acc["bufferView"] = self.view(struct.pack("<" + fmt * len(flat), *flat))
        if normalized:
            acc["normalized"] = True
        if minmax:
            width = len(rows[0]) if isinstance(rows[0], (list, tuple)) else 1
            cols = [[r[i] if width > 1 else r for r in rows] for i in range(width)]
            acc["min"] = [min(c) for c in cols]
            acc["max"] = [max(c) for c in cols]
        if sparse:
            acc.update(sparse)
        self.accessors.append(acc)
        return len(self.accessors) - 1


FLOAT, UBYTE, SHORT, USHORT = 5126, 5121, 5122, 5123


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", "Tentacle.gltf")
    buf = Buffer()

    # File indices: 0 mesh node, 1 j3, 2 j2, 3 j1, 4 j0, 5 root (children before parents).
    root_matrix = mat_trs([0.0, 0.5, -0.25], quat_axis_angle([0, 1, 0], math.radians(30)), [1.5, 1.5, 1.5])
    rest = {
        4: ([0.0, 0.0, 0.0], quat_axis_angle([1, 0, 0], math.radians(5)), [1, 1, 1]),
        3: ([0.0, 1.0, 0.0], quat_axis_angle([0, 0, 1], math.radians(10)), [1, 1, 1]),
        2: ([0.0, 1.0, 0.0], [0, 0, 0, 1], [1, 1, 1]),
        1: ([0.0, 1.0, 0.0], quat_axis_angle([1, 0, 0], math.radians(-15)), [1, 1, 1]),
    }
    chain = [4, 3, 2, 1]  # j0 .. j3
    worlds = {}
    parent_world = root_matrix
    for n in chain:
        worlds[n] = mat_mul(parent_world, mat_trs(*rest[n]))
        parent_world = worlds[n]

    # A ribbon along the chain, in bind-pose world space: 9 rows of 2 vertices.
    positions, joints, weights = [], [], []
    for row in range(9):
        y = row * 0.5
        a = min(int(y), 3)
        b = min(a + 1, 3)
        f = y - int(y) if a < 3 else 0.0
        for side in (-1, 1):
            local = [0.25 * side, y - a, 0.1 * (row % 2)]
            positions.append(apply(worlds[chain[a]], local))
            wa = round(255 * (1 - f))
            third = 20 if row in (3, 5) else 0
            wa -= third
            joints.append([a, b, 0, 0])
            weights.append([wa, 255 - wa - third, third, 0])
    indices = []
    for row in range(8):
        i = 2 * row
        indices += [i, i + 1, i + 2, i + 1, i + 3, i + 2]

    # POSITION replaces rows 4 and 5 through a sparse substitution (same values as the dense data,
    # with the dense rows zeroed, so a reader that skips sparse data gets a visibly wrong mesh).
    sparse_rows = [8, 9, 10, 11]
    dense = [p if i not in sparse_rows else [0.0, 0.0, 0.0] for i, p in enumerate(positions)]
    sparse_index_view = buf.view(struct.pack("<4H", *sparse_rows))
    sparse_value_view = buf.view(struct.pack("<12f", *[x for i in sparse_rows for x in positions[i]]))
    sparse = {"sparse": {"count": 4, "indices": {"bufferView": sparse_index_view, "componentType": USHORT},
                         "values": {"bufferView": sparse_value_view}}}
    pos_acc = buf.accessor("f", dense, "VEC3", FLOAT, sparse=sparse)
    lo = [min(p[i] for p in positions) for i in range(3)]
    hi = [max(p[i] for p in positions) for i in range(3)]
    buf.accessors[pos_acc]["min"], buf.accessors[pos_acc]["max"] = lo, hi
    joint_acc = buf.accessor("B", joints, "VEC4", UBYTE)
    weight_acc = buf.accessor("B", weights, "VEC4", UBYTE, normalized=True)
    index_acc = buf.accessor("H", indices, "SCALAR", USHORT)
    ibm_acc = buf.accessor("f", [column_major(mat_inverse_rigid(worlds[n])) for n in chain], "MAT4", FLOAT)

    # Timelines.
    t_cubic = [0.0, 0.5, 1.25, 2.0]
    t_linear = [0.0, 0.8, 1.6]
    t_step = [0.25, 1.0, 1.5]
    t_cubic2 = [0.0, 1.0, 2.5]
    acc_t_cubic = buf.accessor("f", t_cubic, "SCALAR", FLOAT, minmax=True)
    acc_t_linear = buf.accessor("f", t_linear, "SCALAR", FLOAT, minmax=True)
    acc_t_step = buf.accessor("f", t_step, "SCALAR", FLOAT, minmax=True)
    acc_t_cubic2 = buf.accessor("f", t_cubic2, "SCALAR", FLOAT, minmax=True)

    # j0 rotation, CUBICSPLINE: [in, value, out] per key; tangents are not unit quaternions.
    keys = [quat_axis_angle([0, 0, 1], a) for a in (0.0, 0.6, -0.4, 0.2)]
    cubic_rot = []
    for k, q in enumerate(keys):
        tin = [0.0, 0.0, 0.3 * (k % 2) - 0.1, 0.05]
        tout = [0.05, 0.0, 0.2 - 0.1 * k, 0.0]
        cubic_rot += [tin, q, tout]
    acc_rot0 = buf.accessor("f", cubic_rot, "VEC4", FLOAT)
    # j1 rotation, LINEAR, stored as normalized SHORT: 150° apart (the trigonometric slerp
    # branch), then a key with its sign flipped (the short path is the other way round).
    q1 = [quat_axis_angle([1, 0, 0], 0.0), quat_axis_angle([1, 0, 0], math.radians(150)),
          [-c for c in quat_axis_angle([1, 0.2, 0], math.radians(120))]]
    acc_rot1 = buf.accessor("h", [[round(c * 32767) for c in q] for q in q1], "VEC4", SHORT, normalized=True)
    # j2 translation, STEP.
    acc_tr2 = buf.accessor("f", [[0.0, 1.0, 0.0], [0.3, 1.2, 0.0], [0.0, 0.8, 0.2]], "VEC3", FLOAT)
    # j3 scale, LINEAR, non-uniform.
    acc_sc3 = buf.accessor("f", [[1, 1, 1], [1.5, 0.7, 1.0], [0.8, 1.2, 2.0]], "VEC3", FLOAT)
    # j1 translation, CUBICSPLINE on its own timeline.
    tr1 = []
    for k, v in enumerate([[0.0, 1.0, 0.0], [0.2, 1.1, -0.1], [-0.1, 0.9, 0.1]]):
        tr1 += [[0.1 * k, 0.0, -0.2], v, [0.0, 0.3, 0.1 * k]]
    acc_tr1 = buf.accessor("f", tr1, "VEC3", FLOAT)

    samplers = [
        {"input": acc_t_cubic, "output": acc_rot0, "interpolation": "CUBICSPLINE"},
        {"input": acc_t_linear, "output": acc_rot1, "interpolation": "LINEAR"},
        {"input": acc_t_step, "output": acc_tr2, "interpolation": "STEP"},
        {"input": acc_t_linear, "output": acc_sc3, "interpolation": "LINEAR"},
        {"input": acc_t_cubic2, "output": acc_tr1, "interpolation": "CUBICSPLINE"},
    ]
    channels = [
        {"sampler": 0, "target": {"node": 4, "path": "rotation"}},
        {"sampler": 1, "target": {"node": 3, "path": "rotation"}},
        {"sampler": 2, "target": {"node": 2, "path": "translation"}},
        {"sampler": 3, "target": {"node": 1, "path": "scale"}},
        {"sampler": 4, "target": {"node": 3, "path": "translation"}},
    ]

    nodes = [
        {"name": "ribbon", "mesh": 0, "skin": 0, "translation": [5.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0]},
    ]
    for n, name in zip([1, 2, 3, 4], ["j3", "j2", "j1", "j0"]):
        t, q, s = rest[n]
        node = {"name": name, "translation": t, "rotation": q}
        child = {4: 3, 3: 2, 2: 1}.get(n)
        if child is not None:
            node["children"] = [child]
        nodes.append(node)
    nodes.append({"name": "root", "matrix": column_major(root_matrix), "children": [4, 0]})

    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_tentacle.py"},
        "scene": 0,
        "scenes": [{"nodes": [5]}],
        "nodes": nodes,
        "meshes": [{"name": "ribbon", "primitives": [{"attributes": {"POSITION": pos_acc, "JOINTS_0": joint_acc,
                                                                      "WEIGHTS_0": weight_acc},
                                                       "indices": index_acc}]}],
        "skins": [{"joints": chain, "inverseBindMatrices": ibm_acc, "skeleton": 4}],
        "animations": [{"name": "Wave", "samplers": samplers, "channels": channels}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buf.data)).decode()}],
    }
    with open(out, "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")
    print(out)


if __name__ == "__main__":
    main()
