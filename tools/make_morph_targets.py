#!/usr/bin/env python3
"""Writes MorphSparse.gltf and MorphSkin.gltf: small glTF files whose morph targets exercise what
SimpleMorph (two dense POSITION targets, one LINEAR channel) does not.

Run: python3 tools/make_morph_targets.py   (writes both into tests/assets/; no third-party packages)

MorphSparse.gltf, four root nodes, no skin:
- mesh 0 "petal" (a 4 x 3 vertex grid with NORMAL and TANGENT) has three targets named by
  `extras.targetNames` ["lift", "twist", "bulge"], each with POSITION, NORMAL and TANGENT deltas:
  "lift" POSITION is a sparse accessor with no bufferView (u8 indices), "twist" POSITION is
  sparse over a bufferView (u16 indices) and its NORMAL sparse with no bufferView (u32 indices);
  the mesh's default `weights` are [0.25, 0, 0.5];
- nodes 0, 1 and 2 share mesh 0: node 0 uses the default weights, node 1 overrides them with
  its own `weights` [1, 0.5, 0], node 2 is driven by a CUBICSPLINE `weights` channel;
- node 3 carries mesh 1 "twin": two primitives with two targets each (primitive 0's second
  target has NORMAL deltas, its first none; primitive 1's targets are POSITION only), no default
  weights (so zeros), and its weights, translation and rotation are animated;
- clip 0 "Cubic": node 2 weights CUBICSPLINE (keys 0.5, 1.25, 2.0: first key after 0, in- and
  out-tangents differ), node 3 weights LINEAR (keys 0.25, 1.0, 1.75), node 3 translation LINEAR
  (keys 0.25, 1.75) and rotation LINEAR (keys 0, 1, 2);
- clip 1 "Step": node 1 weights STEP (keys 0.2, 0.6, 1.0), so node 1 leaves its override only
  while this clip plays and node 2 shows the mesh's default weights.

MorphSkin.gltf, morph and skin on one mesh:
- a six-sided tube of 8 rings (48 vertices, NORMAL) skinned to a chain of three joints (two
  influences per vertex, u8 JOINTS_0, float WEIGHTS_0, inverse bind matrices);
- twelve dense POSITION + NORMAL targets, each a bump on its own part of the tube, named in
  `extras.targetNames`;
- clip 0 "Flex": LINEAR weights for all twelve targets (most non-zero at every key) and LINEAR
  rotations of joints 1 and 2, on one timeline 0 .. 2 s;
- clip 1 "Pulse": CUBICSPLINE weights for all twelve targets (keys 0.25, 1.0, 1.5) and a STEP
  translation of the root joint.
"""
import base64
import json
import math
import os
import struct

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
INDEX_FORMAT = {UBYTE: "B", USHORT: "H", UINT: "I"}


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def quat_axis_angle(axis, degrees):
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(math.radians(degrees) / 2) / n
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(math.radians(degrees) / 2)]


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

    def _add(self, accessor):
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def floats(self, rows, type_, minmax=False):
        """A dense float accessor; rows are lists (VECn, MAT4) or numbers (SCALAR)."""
        flat = [x for row in rows for x in (row if isinstance(row, list) else [row])]
        acc = {"bufferView": self.view(struct.pack("<%df" % len(flat), *flat)), "componentType": FLOAT,
               "count": len(rows), "type": type_}
        if minmax:
            acc.update(bounds([row if isinstance(row, list) else [row] for row in rows]))
        return self._add(acc)

    def ints(self, rows, type_, component):
        flat = [x for row in rows for x in (row if isinstance(row, list) else [row])]
        fmt = "<%d%s" % (len(flat), INDEX_FORMAT[component])
        return self._add({"bufferView": self.view(struct.pack(fmt, *flat)), "componentType": component,
                          "count": len(rows), "type": type_})

    def sparse_vec3(self, count, substitutions, index_component, dense=None):
        """A VEC3 float accessor of `count` rows: `dense` (or zeros when None, with no bufferView)
        with the rows in `substitutions` ({index: row}) replaced through sparse storage."""
        indices = sorted(substitutions)
        acc = {"componentType": FLOAT, "count": count, "type": "VEC3", "sparse": {
            "count": len(indices),
            "indices": {"bufferView": self.view(struct.pack("<%d%s" % (len(indices), INDEX_FORMAT[index_component]), *indices)),
                        "componentType": index_component},
            "values": {"bufferView": self.view(b"".join(struct.pack("<3f", *substitutions[i]) for i in indices))},
        }}
        if dense is not None:
            acc["bufferView"] = self.view(b"".join(struct.pack("<3f", *row) for row in dense))
        resolved = [substitutions.get(i, dense[i] if dense is not None else [0.0, 0.0, 0.0]) for i in range(count)]
        acc.update(bounds(resolved))
        return self._add(acc)

    def uri(self):
        return "data:application/octet-stream;base64," + base64.b64encode(bytes(self.data)).decode()


def bounds(rows):
    width = len(rows[0])
    return {"min": [min(f32(r[i]) for r in rows) for i in range(width)],
            "max": [max(f32(r[i]) for r in rows) for i in range(width)]}


def grid(columns, rows, x0, y0, dx, dy):
    positions = [[x0 + c * dx, y0 + r * dy, 0.0] for r in range(rows) for c in range(columns)]
    indices = []
    for r in range(rows - 1):
        for c in range(columns - 1):
            a = r * columns + c
            indices += [a, a + 1, a + columns, a + 1, a + columns + 1, a + columns]
    return positions, indices


def write(name, gltf, buf):
    gltf["accessors"] = buf.accessors
    gltf["bufferViews"] = buf.views
    gltf["buffers"] = [{"byteLength": len(buf.data), "uri": buf.uri()}]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", name)
    with open(out, "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")
    print(os.path.normpath(out))


def morph_sparse():
    buf = Buffer()

    # Mesh 0 "petal": vertex v = 4 * row + column at (column / 3, row / 2, 0).
    positions, indices = grid(4, 3, 0.0, 0.0, 1.0 / 3.0, 0.5)
    count = len(positions)
    petal = {
        "POSITION": buf.floats(positions, "VEC3", minmax=True),
        "NORMAL": buf.floats([[0.0, 0.0, 1.0]] * count, "VEC3"),
        "TANGENT": buf.floats([[1.0, 0.0, 0.0, 1.0]] * count, "VEC4"),
    }
    petal_indices = buf.ints(indices, "SCALAR", USHORT)
    column = [v % 4 for v in range(count)]
    row = [v // 4 for v in range(count)]
    # "lift": the right column rises 0.6, vertex 6 rises 0.3; only those four rows are stored.
    lift = {
        "POSITION": buf.sparse_vec3(count, {3: [0.0, 0.0, 0.6], 6: [0.0, 0.0, 0.3], 7: [0.0, 0.0, 0.6],
                                            11: [0.0, 0.0, 0.6]}, UBYTE),
        "NORMAL": buf.floats([[-0.4, 0.0, -0.08] if column[v] >= 2 else [0.0, 0.0, 0.0] for v in range(count)], "VEC3"),
        "TANGENT": buf.floats([[-0.08, 0.0, 0.4] if column[v] >= 2 else [0.0, 0.0, 0.0] for v in range(count)], "VEC3"),
    }
    # "twist": every vertex moves 0.1 up +Y (the dense rows), the left column instead moves
    # (-0.2, 0, 0.3) and its top vertex (-0.2, 0.1, 0.3) (the sparse rows over them).
    left = {0: [0.3, 0.0, -0.05], 4: [0.3, 0.0, -0.05], 8: [0.3, 0.0, -0.05]}
    twist = {
        "POSITION": buf.sparse_vec3(count, {0: [-0.2, 0.0, 0.3], 4: [-0.2, 0.0, 0.3], 8: [-0.2, 0.1, 0.3]}, USHORT,
                                    dense=[[0.0, 0.1, 0.0]] * count),
        "NORMAL": buf.sparse_vec3(count, left, UINT),
        "TANGENT": buf.floats([[0.0, 0.0, 0.05 * row[v]] for v in range(count)], "VEC3"),
    }
    # "bulge": the two middle columns come forward, the middle row most.
    bulge_z = [(0.4 if row[v] == 1 else 0.2) if column[v] in (1, 2) else 0.0 for v in range(count)]
    bulge = {
        "POSITION": buf.floats([[0.0, 0.0, z] for z in bulge_z], "VEC3", minmax=True),
        "NORMAL": buf.floats([[0.2 * (column[v] - 1.5), 0.15 * (row[v] - 1), 0.0] for v in range(count)], "VEC3"),
        "TANGENT": buf.floats([[0.0, 0.0, -0.1 * (column[v] - 1.5)] for v in range(count)], "VEC3"),
    }

    # Mesh 1 "twin": two 3 x 3 grids, one above the other, with the same two targets.
    twin_primitives = []
    for p, y0 in enumerate((0.0, 1.25)):
        pos, idx = grid(3, 3, 0.0, y0, 0.5, 0.5)
        n = len(pos)
        attributes = {"POSITION": buf.floats(pos, "VEC3", minmax=True),
                      "NORMAL": buf.floats([[0.0, 0.0, 1.0]] * n, "VEC3")}
        # "stretch" widens along +X, "curl" bends the grid towards +Z (primitive 1 backwards).
        stretch = {"POSITION": buf.floats([[0.5 * q[0], 0.0, 0.0] for q in pos], "VEC3", minmax=True)}
        if p == 0:
            curl = {"POSITION": buf.floats([[0.0, 0.0, 0.4 * q[1] * q[1]] for q in pos], "VEC3", minmax=True),
                    "NORMAL": buf.floats([[0.0, -0.6 * q[1], 0.0] for q in pos], "VEC3")}
        else:
            curl = {"POSITION": buf.floats([[0.0, 0.1 * (q[0] - 0.5), -0.3] for q in pos], "VEC3", minmax=True)}
        twin_primitives.append({"attributes": attributes, "indices": buf.ints(idx, "SCALAR", USHORT),
                                "targets": [stretch, curl]})

    # Clip 0 "Cubic". CUBICSPLINE weights: per key, the in-tangents of all three targets, then
    # the three values, then the three out-tangents.
    cubic_times = buf.floats([0.5, 1.25, 2.0], "SCALAR", minmax=True)
    cubic_keys = [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.6, 0.0, -0.8]),
        ([0.4, 1.0, 0.0], [1.0, 0.5, 0.25], [-0.4, 1.0, 0.0]),
        ([0.0, 0.0, 0.0], [0.2, 1.0, 0.0], [0.0, 0.0, 0.0]),
    ]
    cubic_weights = buf.floats([w for key in cubic_keys for part in key for w in part], "SCALAR")
    twin_times = buf.floats([0.25, 1.0, 1.75], "SCALAR", minmax=True)
    twin_weights = buf.floats([0.0, 0.0, 1.0, 0.2, 0.4, 1.0], "SCALAR")
    move_times = buf.floats([0.25, 1.75], "SCALAR", minmax=True)
    move = buf.floats([[2.0, 0.0, 0.0], [2.5, 0.5, 0.0]], "VEC3")
    turn_times = buf.floats([0.0, 1.0, 2.0], "SCALAR", minmax=True)
    turn = buf.floats([quat_axis_angle([0, 1, 0], a) for a in (0.0, 30.0, 0.0)], "VEC4")
    # Clip 1 "Step".
    step_times = buf.floats([0.2, 0.6, 1.0], "SCALAR", minmax=True)
    step_weights = buf.floats([0.0, 1.0, 0.0, 0.5, 0.0, 1.0, 1.0, 1.0, 1.0], "SCALAR")

    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_morph_targets.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"name": "petal_default", "mesh": 0, "translation": [-4.0, 0.0, 0.0]},
            {"name": "petal_override", "mesh": 0, "translation": [-2.5, 0.0, 0.0], "weights": [1.0, 0.5, 0.0]},
            {"name": "petal_cubic", "mesh": 0, "translation": [-1.0, 0.0, 0.0]},
            {"name": "twin", "mesh": 1, "translation": [2.0, 0.0, 0.0]},
        ],
        "meshes": [
            {"name": "petal", "weights": [0.25, 0.0, 0.5], "extras": {"targetNames": ["lift", "twist", "bulge"]},
             "primitives": [{"attributes": petal, "indices": petal_indices, "targets": [lift, twist, bulge]}]},
            {"name": "twin", "extras": {"targetNames": ["stretch", "curl"]}, "primitives": twin_primitives},
        ],
        "animations": [
            {"name": "Cubic",
             "samplers": [
                 {"input": cubic_times, "output": cubic_weights, "interpolation": "CUBICSPLINE"},
                 {"input": twin_times, "output": twin_weights, "interpolation": "LINEAR"},
                 {"input": move_times, "output": move, "interpolation": "LINEAR"},
                 {"input": turn_times, "output": turn, "interpolation": "LINEAR"},
             ],
             "channels": [
                 {"sampler": 0, "target": {"node": 2, "path": "weights"}},
                 {"sampler": 1, "target": {"node": 3, "path": "weights"}},
                 {"sampler": 2, "target": {"node": 3, "path": "translation"}},
                 {"sampler": 3, "target": {"node": 3, "path": "rotation"}},
             ]},
            {"name": "Step",
             "samplers": [{"input": step_times, "output": step_weights, "interpolation": "STEP"}],
             "channels": [{"sampler": 0, "target": {"node": 1, "path": "weights"}}]},
        ],
    }
    write("MorphSparse.gltf", gltf, buf)


RING = 6
RINGS = 8
RING_SPACING = 0.25
RADIUS = 0.2
JOINT_HEIGHTS = [0.0, 0.75, 1.5]
TARGETS = 12


def morph_skin():
    buf = Buffer()

    # Vertex v = RING * ring + side, at height ring * RING_SPACING, angle side * 60°.
    positions, normals, joints, weights = [], [], [], []
    for ring in range(RINGS):
        y = ring * RING_SPACING
        # Hat functions of height around each joint; above the last joint, all on the last.
        raw = [max(0.0, 1.0 - abs(y - h) / 0.75) for h in JOINT_HEIGHTS]
        if y >= JOINT_HEIGHTS[-1]:
            raw = [0.0, 0.0, 1.0]
        used = [j for j in range(3) if raw[j] > 0]
        for side in range(RING):
            a = 2 * math.pi * side / RING
            positions.append([RADIUS * math.cos(a), y, RADIUS * math.sin(a)])
            normals.append([math.cos(a), 0.0, math.sin(a)])
            joints.append((used + [0, 0, 0, 0])[:4])
            weights.append(([raw[j] for j in used] + [0.0, 0.0, 0.0, 0.0])[:4])
    indices = []
    for ring in range(RINGS - 1):
        for side in range(RING):
            a = ring * RING + side
            b = ring * RING + (side + 1) % RING
            indices += [a, a + RING, b, b, a + RING, b + RING]

    # Target k is a bump centred on ring (5k mod 8), side (k mod 6): outwards along the normal,
    # falling off over about one ring and one side.
    targets, names = [], []
    for k in range(TARGETS):
        centre_ring, centre_side = (5 * k) % RINGS, k % RING
        deltas, normal_deltas = [], []
        for v in range(len(positions)):
            ring, side = divmod(v, RING)
            around = min((side - centre_side) % RING, (centre_side - side) % RING)
            falloff = math.exp(-((ring - centre_ring) ** 2) / 1.5 - around ** 2 / 1.0)
            n = normals[v]
            deltas.append([0.12 * falloff * n[0], 0.05 * falloff, 0.12 * falloff * n[2]])
            normal_deltas.append([0.0, -0.3 * falloff * (ring - centre_ring), 0.0])
        targets.append({"POSITION": buf.floats(deltas, "VEC3", minmax=True), "NORMAL": buf.floats(normal_deltas, "VEC3")})
        names.append("bump_%02d" % k)

    attributes = {
        "POSITION": buf.floats(positions, "VEC3", minmax=True),
        "NORMAL": buf.floats(normals, "VEC3"),
        "JOINTS_0": buf.ints(joints, "VEC4", UBYTE),
        "WEIGHTS_0": buf.floats(weights, "VEC4"),
    }
    index_accessor = buf.ints(indices, "SCALAR", USHORT)
    # Joint j sits at JOINT_HEIGHTS[j] in the bind pose: its inverse bind is a translation down.
    ibm = buf.floats([[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -h, 0, 1] for h in JOINT_HEIGHTS], "MAT4")

    # Clip 0 "Flex": weight k at key i is 0.5 + 0.5 sin(0.9 k + 1.3 i), to three decimals.
    flex_times = buf.floats([0.0, 0.5, 1.0, 1.5, 2.0], "SCALAR", minmax=True)
    flex_weights = buf.floats([round(0.5 + 0.5 * math.sin(0.9 * k + 1.3 * i), 3)
                               for i in range(5) for k in range(TARGETS)], "SCALAR")
    bend_1 = buf.floats([quat_axis_angle([0, 0, 1], a) for a in (0.0, 20.0, 0.0, -20.0, 0.0)], "VEC4")
    bend_2 = buf.floats([quat_axis_angle([1, 0, 0], a) for a in (0.0, 30.0, 45.0, 30.0, 0.0)], "VEC4")
    # Clip 1 "Pulse": CUBICSPLINE, per key all twelve in-tangents, values, then out-tangents.
    pulse_times = buf.floats([0.25, 1.0, 1.5], "SCALAR", minmax=True)
    pulse = []
    for i in range(3):
        pulse += [round(0.5 * math.cos(0.7 * k + i), 3) for k in range(TARGETS)]
        pulse += [round(0.5 + 0.5 * math.sin(1.1 * k - 2.0 * i), 3) for k in range(TARGETS)]
        pulse += [round(-0.8 * math.sin(0.5 * k + i), 3) for k in range(TARGETS)]
    pulse_weights = buf.floats(pulse, "SCALAR")
    hop_times = buf.floats([0.25, 0.75, 1.25], "SCALAR", minmax=True)
    hop = buf.floats([[0.0, 0.0, 0.0], [0.0, 0.2, 0.1], [0.1, 0.0, 0.0]], "VEC3")

    nodes = [{"name": "tube", "mesh": 0, "skin": 0}]
    for j, h in enumerate(JOINT_HEIGHTS):
        node = {"name": "joint_%d" % j, "translation": [0.0, h - (JOINT_HEIGHTS[j - 1] if j else 0.0), 0.0]}
        if j + 1 < len(JOINT_HEIGHTS):
            node["children"] = [j + 2]
        nodes.append(node)
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_morph_targets.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": nodes,
        "meshes": [{"name": "tube", "extras": {"targetNames": names},
                    "primitives": [{"attributes": attributes, "indices": index_accessor, "targets": targets}]}],
        "skins": [{"joints": [1, 2, 3], "inverseBindMatrices": ibm, "skeleton": 1}],
        "animations": [
            {"name": "Flex",
             "samplers": [
                 {"input": flex_times, "output": flex_weights, "interpolation": "LINEAR"},
                 {"input": flex_times, "output": bend_1, "interpolation": "LINEAR"},
                 {"input": flex_times, "output": bend_2, "interpolation": "LINEAR"},
             ],
             "channels": [
                 {"sampler": 0, "target": {"node": 0, "path": "weights"}},
                 {"sampler": 1, "target": {"node": 2, "path": "rotation"}},
                 {"sampler": 2, "target": {"node": 3, "path": "rotation"}},
             ]},
            {"name": "Pulse",
             "samplers": [
                 {"input": pulse_times, "output": pulse_weights, "interpolation": "CUBICSPLINE"},
                 {"input": hop_times, "output": hop, "interpolation": "STEP"},
             ],
             "channels": [
                 {"sampler": 0, "target": {"node": 0, "path": "weights"}},
                 {"sampler": 1, "target": {"node": 1, "path": "translation"}},
             ]},
        ],
    }
    write("MorphSkin.gltf", gltf, buf)


def main():
    morph_sparse()
    morph_skin()


if __name__ == "__main__":
    main()
