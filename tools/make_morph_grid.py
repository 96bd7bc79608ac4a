#!/usr/bin/env python3
"""Synthetic morph-target glTF "MorphGrid" for morphing benchmarks (plain python3, no third-party packages).

Run: python3 tools/make_morph_grid.py [--vertices 10000] [--targets 8] [--active T] [--duration 2] [--fps 10]
                                      [-o morph_grid_<vertices>_<targets>.glb]
     (an output name ending in .gltf writes JSON with the buffer embedded as a base64 data URI)

Mesh: one unskinned primitive, a square grid in the XZ plane (side ceil(sqrt(--vertices)) vertices,
  so at least --vertices of them), two triangles per cell, NORMAL up +Y; u32 indices past 65,535
  vertices.
Targets: --targets dense POSITION + NORMAL targets, target k a smooth bump (a Gaussian of
  height 0.3) centred at the k-th point of a low-discrepancy sequence over the grid, its NORMAL
  deltas those of the bumped surface.
Animation "Wave": --duration seconds sampled at --fps keys/s, LINEAR weights where target k < --active
  follows 0.5 + 0.45 sin(2 pi t / duration + 2 pi k / targets), never below 0.05, and the other
  targets stay 0; plus a LINEAR translation of the node (a small bob), so the clip exists and the
  mesh moves even with no targets.
"""
import argparse
import base64
import json
import math
import struct
import sys

SIGMA = 0.25
HEIGHT = 0.3


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def add(self, fmt, values, count, type_, component, target=None, minmax=None):
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": struct.calcsize("<%d%s" % (len(values), fmt))}
        if target:
            view["target"] = target
        self.data += struct.pack("<%d%s" % (len(values), fmt), *values)
        self.views.append(view)
        acc = {"bufferView": len(self.views) - 1, "componentType": component, "count": count, "type": type_}
        if minmax:
            acc["min"], acc["max"] = minmax
        self.accessors.append(acc)
        return len(self.accessors) - 1


def vec3_bounds(flat):
    return ([min(f32(v) for v in flat[c::3]) for c in range(3)], [max(f32(v) for v in flat[c::3]) for c in range(3)])


def bump_centre(k):
    """The k-th point of the R2 sequence, scaled into [-0.8, 0.8]^2."""
    g = 1.32471795724474602596
    return (-0.8 + 1.6 * ((0.5 + k / g) % 1.0), -0.8 + 1.6 * ((0.5 + k / (g * g)) % 1.0))


def build_gltf(vertices, targets, active, duration, fps):
    side = max(2, math.ceil(math.sqrt(vertices)))
    count = side * side
    buf = Buffer()
    xs = [-1.0 + 2.0 * i / (side - 1) for i in range(side)]
    positions = [c for z in xs for x in xs for c in (x, 0.0, z)]
    a_pos = buf.add("f", positions, count, "VEC3", 5126, target=34962, minmax=vec3_bounds(positions))
    a_nrm = buf.add("f", [0.0, 1.0, 0.0] * count, count, "VEC3", 5126, target=34962)
    indices = []
    for r in range(side - 1):
        for c in range(side - 1):
            a = r * side + c
            indices += [a, a + side, a + 1, a + 1, a + side, a + side + 1]
    wide = count > 65535
    a_idx = buf.add("I" if wide else "H", indices, len(indices), "SCALAR", 5125 if wide else 5123, target=34963)

    target_accessors = []
    for k in range(targets):
        cx, cz = bump_centre(k)
        deltas, normal_deltas = [], []
        for z in xs:
            for x in xs:
                h = HEIGHT * math.exp(-((x - cx) ** 2 + (z - cz) ** 2) / (2 * SIGMA * SIGMA))
                # The bumped surface y = h(x, z) has normal (-dh/dx, 1, -dh/dz), normalised.
                nx, nz = h * (x - cx) / (SIGMA * SIGMA), h * (z - cz) / (SIGMA * SIGMA)
                n = math.sqrt(nx * nx + 1.0 + nz * nz)
                deltas += [0.0, h, 0.0]
                normal_deltas += [nx / n, 1.0 / n - 1.0, nz / n]
        target_accessors.append({
            "POSITION": buf.add("f", deltas, count, "VEC3", 5126, target=34962, minmax=vec3_bounds(deltas)),
            "NORMAL": buf.add("f", normal_deltas, count, "VEC3", 5126, target=34962),
        })

    nkeys = int(round(duration * fps)) + 1
    times = [k / fps for k in range(nkeys)]
    times[-1] = duration
    a_time = buf.add("f", times, nkeys, "SCALAR", 5126, minmax=([f32(times[0])], [f32(times[-1])]))
    bob = [c for t in times for c in (0.0, 0.1 * math.sin(2 * math.pi * t / duration), 0.0)]
    a_bob = buf.add("f", bob, nkeys, "VEC3", 5126)
    samplers = [{"input": a_time, "output": a_bob, "interpolation": "LINEAR"}]
    channels = [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]
    if targets:
        weights = [0.5 + 0.45 * math.sin(2 * math.pi * (t / duration + k / targets)) if k < active else 0.0
                   for t in times for k in range(targets)]
        a_weights = buf.add("f", weights, nkeys * targets, "SCALAR", 5126)
        samplers.append({"input": a_time, "output": a_weights, "interpolation": "LINEAR"})
        channels.append({"sampler": 1, "target": {"node": 0, "path": "weights"}})

    primitive = {"attributes": {"POSITION": a_pos, "NORMAL": a_nrm}, "indices": a_idx, "mode": 4}
    if targets:
        primitive["targets"] = target_accessors
    gltf = {
        "asset": {"version": "2.0", "generator": "make_morph_grid.py"},
        "scene": 0,
        "scenes": [{"name": "MorphGrid", "nodes": [0]}],
        "nodes": [{"name": "morph_grid", "mesh": 0}],
        "meshes": [{"name": "morph_grid", "primitives": [primitive]}],
        "animations": [{"name": "Wave", "samplers": samplers, "channels": channels}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data)}],
    }
    return gltf, bytes(buf.data), count


def write_glb(path, gltf, binary):
    js = json.dumps(gltf, separators=(",", ":")).encode("utf-8")
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def write_gltf(path, gltf, binary):
    gltf["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(binary).decode("ascii")
    with open(path, "w") as f:
        json.dump(gltf, f, separators=(",", ":"))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vertices", type=int, default=10000, help="at least this many vertices (default 10000)")
    ap.add_argument("--targets", type=int, default=8, help="morph target count (default 8)")
    ap.add_argument("--active", type=int, help="targets with non-zero weights (default all)")
    ap.add_argument("--duration", type=float, default=2.0, help="clip length in seconds (default 2)")
    ap.add_argument("--fps", type=float, default=10.0, help="keys per second (default 10)")
    ap.add_argument("-o", "--output", help="output .glb (or .gltf, embedded); default morph_grid_<vertices>_<targets>.glb")
    args = ap.parse_args(argv)
    if args.vertices < 1 or args.targets < 0 or args.duration <= 0 or args.fps <= 0:
        ap.error("--vertices must be at least 1, --targets at least 0, --duration and --fps positive")
    active = args.targets if args.active is None else args.active
    if not 0 <= active <= args.targets:
        ap.error("--active must be between 0 and --targets")
    out = args.output or "morph_grid_%d_%d.glb" % (args.vertices, args.targets)
    gltf, binary, count = build_gltf(args.vertices, args.targets, active, args.duration, args.fps)
    if out.endswith(".gltf"):
        write_gltf(out, gltf, binary)
    else:
        write_glb(out, gltf, binary)
    keys = gltf["accessors"][gltf["animations"][0]["samplers"][0]["input"]]["count"]
    print("%s: %d vertices, %d targets (%d active), %d keys" % (out, count, args.targets, active, keys))


if __name__ == "__main__":
    main(sys.argv[1:])
