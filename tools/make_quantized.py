#!/usr/bin/env python3
"""Writes Quantized.gltf: one small surface in every vertex encoding KHR_mesh_quantization allows.

Run: python3 tools/make_quantized.py   (writes tests/assets/Quantized.gltf; no third-party packages)

- mesh "reference": a 3x3 grid (nine vertices, eight triangles) with float POSITION, NORMAL,
  TANGENT and TEXCOORD_0, and two float morph targets (POSITION, NORMAL and TANGENT deltas,
  default weights 0.5 and 0.5);
- eight meshes "POSITION <type>[ normalized]", one per POSITION encoding of the extension's
  table (BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT, each normalized or not), the same grid
  quantized on a uniform grid whose dequantization (scale and offset) is the node's transform,
  as the extension prescribes. Each also carries TEXCOORD_0 in the same encoding (dequantized by
  KHR_texture_transform on its material's base colour texture), NORMAL and TANGENT in
  normalized BYTE or SHORT, and the four signed ones carry the two morph targets with POSITION
  deltas in their own encoding and NORMAL/TANGENT deltas in normalized BYTE or SHORT;
- a two-joint skin bent by a LINEAR clip, drawn by "skinned reference" (float positions) and by
  "skinned SHORT" and "skinned UNSIGNED_SHORT normalized", whose dequantization is folded into
  their skins' inverse bind matrices (the extension's note for skinned meshes).

Every quantized mesh, placed, is the reference within half a quantization step per axis.
"""
import base64
import json
import math
import os
import struct
import zlib

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets", "Quantized.gltf")

# componentType: (struct format, bits, signed)
TYPES = {
    "BYTE": (5120, "b", 8, True),
    "UNSIGNED_BYTE": (5121, "B", 8, False),
    "SHORT": (5122, "h", 16, True),
    "UNSIGNED_SHORT": (5123, "H", 16, False),
}

GRID = [(x, y) for y in range(3) for x in range(3)]
TRIANGLES = [i for r in range(2) for c in range(2)
             for i in (3 * r + c, 3 * r + c + 1, 3 * r + c + 3, 3 * r + c + 3, 3 * r + c + 1, 3 * r + c + 4)]


def grey_png():
    """A 1x1 opaque mid-grey RGB PNG."""
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00\x80\x80\x80")) + chunk(b"IEND", b""))


def normalize(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


def surface():
    """Positions, normals, tangents and texture coordinates of the reference grid."""
    positions = [(-0.7 + 1.0 * x, 0.2 + 0.9 * y, -0.3 + 0.35 * ((x * 7 + y * 3) % 3)) for x, y in GRID]
    normals = [normalize((0.3 * (x - 1), -0.2 * (y - 1), 1.0)) for x, y in GRID]
    tangents = [normalize((1.0, 0.1 * y, -0.3 * (x - 1))) + (1.0 if (x + y) % 2 else -1.0,) for x, y in GRID]
    uvs = [(0.1 + 0.37 * x, 0.8 - 0.33 * y) for x, y in GRID]
    return positions, normals, tangents, uvs


def targets():
    """Two morph targets: POSITION, NORMAL and TANGENT deltas."""
    out = []
    for k in range(2):
        dp = [(0.15 * math.sin(i + k), 0.1 * math.cos(2 * i + k), 0.2 * (k - 0.5)) for i in range(len(GRID))]
        dn = [(0.05 * (k + 1), -0.04 * ((i % 3) - 1), 0.0) for i in range(len(GRID))]
        dt = [(0.0, 0.03 * (k - 0.5), 0.02 * ((i % 2) - 0.5)) for i in range(len(GRID))]
        out.append((dp, dn, dt))
    return out


class Writer:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def add(self, values, type_name, components, normalized=False, minmax=False, stride_align=True):
        """An accessor of `values` (tuples) in `type_name` ("FLOAT" or a TYPES key)."""
        if type_name == "FLOAT":
            component, fmt, size = 5126, "f", 4
        else:
            component, fmt = TYPES[type_name][0], TYPES[type_name][1]
            size = TYPES[type_name][2] // 8
        element = size * components
        stride = (element + 3) // 4 * 4 if stride_align else element
        while len(self.data) % 4:
            self.data.append(0)
        start = len(self.data)
        for v in values:
            packed = struct.pack("<" + fmt * components, *v)
            self.data.extend(packed + bytes(stride - len(packed)))
        view = {"buffer": 0, "byteOffset": start, "byteLength": len(self.data) - start}
        if stride != element:
            view["byteStride"] = stride
        self.views.append(view)
        kind = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}[components]
        accessor = {"bufferView": len(self.views) - 1, "componentType": component,
                    "count": len(values), "type": kind}
        if normalized:
            accessor["normalized"] = True
        if minmax:
            accessor["min"] = [min(v[i] for v in values) for i in range(components)]
            accessor["max"] = [max(v[i] for v in values) for i in range(components)]
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def grid_of(type_name, normalized, lo, hi):
    """The uniform grid a type stores values of [lo, hi] (each axis) on: (scale, offset, quantize),
    where value = offset + scale * decoded and quantize(value) gives the stored integer."""
    _, _, bits, signed = TYPES[type_name]
    extent = max(h - l for l, h in zip(lo, hi))
    top = (1 << (bits - 1)) - 1 if signed else (1 << bits) - 1
    if signed:
        offset = [(l + h) / 2 for l, h in zip(lo, hi)]
        step = extent / 2 / top
    else:
        offset = list(lo)
        step = extent / top
    # A normalized integer decodes to q / top, so its scale is top steps.
    scale = step * top if normalized else step

    def quantize(v, with_offset=True):
        return tuple(max(-top, min(top, round((c - (o if with_offset else 0.0)) / step)))
                     for c, o in zip(v, offset))
    return scale, offset, quantize


def snorm(v, type_name):
    top = (1 << (TYPES[type_name][2] - 1)) - 1
    return tuple(round(c * top) for c in v)


def main():
    w = Writer()
    positions, normals, tangents, uvs = surface()
    morphs = targets()
    indices = w.add([(i,) for i in TRIANGLES], "UNSIGNED_SHORT", 1, stride_align=False)
    w.views[-1]["target"] = 34963
    grey = base64.b64encode(grey_png()).decode()

    meshes, nodes, materials = [], [], []

    def material(name, transform=None, textured=True):
        if not textured:
            materials.append({"name": name, "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.3, 1.0]}})
            return len(materials) - 1
        texture = {"index": 0}
        if transform:
            texture["extensions"] = {"KHR_texture_transform": transform}
        materials.append({"name": name, "pbrMetallicRoughness": {"baseColorTexture": texture,
                                                                 "metallicFactor": 0.0}})
        return len(materials) - 1

    # The reference, in floats.
    reference_targets = []
    for dp, dn, dt in morphs:
        reference_targets.append({"POSITION": w.add(dp, "FLOAT", 3, minmax=True),
                                  "NORMAL": w.add(dn, "FLOAT", 3), "TANGENT": w.add(dt, "FLOAT", 3)})
    meshes.append({"name": "reference", "weights": [0.5, 0.5], "primitives": [{
        "attributes": {"POSITION": w.add(positions, "FLOAT", 3, minmax=True),
                       "NORMAL": w.add(normals, "FLOAT", 3), "TANGENT": w.add(tangents, "FLOAT", 4),
                       "TEXCOORD_0": w.add(uvs, "FLOAT", 2)},
        "indices": indices, "material": material("reference"), "targets": reference_targets}]})
    nodes.append({"name": "reference", "mesh": 0})

    lo = [min(p[i] for p in positions) for i in range(3)]
    hi = [max(p[i] for p in positions) for i in range(3)]
    uv_lo = [min(t[i] for t in uvs) for i in range(2)]
    uv_hi = [max(t[i] for t in uvs) for i in range(2)]
    for type_name in ("BYTE", "UNSIGNED_BYTE", "SHORT", "UNSIGNED_SHORT"):
        for normalized in (False, True):
            name = f"POSITION {type_name}" + (" normalized" if normalized else "")
            scale, offset, quantize = grid_of(type_name, normalized, lo, hi)
            q = [quantize(p) for p in positions]
            uv_scale, uv_offset, uv_quantize = grid_of(type_name, normalized, uv_lo, uv_hi)
            direction = "BYTE" if TYPES[type_name][2] == 8 else "SHORT"
            other = "SHORT" if direction == "BYTE" else "BYTE"
            attributes = {
                "POSITION": w.add(q, type_name, 3, normalized, minmax=True),
                "NORMAL": w.add([snorm(n, direction) for n in normals], direction, 3, True),
                "TANGENT": w.add([snorm(t, other) for t in tangents], other, 4, True),
                "TEXCOORD_0": w.add([uv_quantize(t) for t in uvs], type_name, 2, normalized),
            }
            primitive = {"attributes": attributes, "indices": indices}
            mesh = {"name": name, "primitives": [primitive]}
            if TYPES[type_name][3]:
                primitive["targets"] = [{
                    "POSITION": w.add([quantize(d, with_offset=False) for d in dp], type_name, 3, normalized, minmax=True),
                    "NORMAL": w.add([snorm(d, direction) for d in dn], direction, 3, True),
                    "TANGENT": w.add([snorm(d, other) for d in dt], other, 3, True),
                } for dp, dn, dt in morphs]
                mesh["weights"] = [0.5, 0.5]
            primitive["material"] = material(name, {"offset": uv_offset, "scale": [uv_scale, uv_scale]})
            meshes.append(mesh)
            nodes.append({"name": name, "mesh": len(meshes) - 1, "translation": offset, "scale": [scale] * 3})

    # The skin: a strip up +Y on two joints, the upper one bent by the clip.
    strip = [(x, 0.3 * r, 0.1 * x) for r in range(9) for x in (-0.2, 0.2)]
    strip_triangles = [i for r in range(8) for i in (2 * r, 2 * r + 1, 2 * r + 2, 2 * r + 2, 2 * r + 1, 2 * r + 3)]
    strip_indices = w.add([(i,) for i in strip_triangles], "UNSIGNED_SHORT", 1, stride_align=False)
    w.views[-1]["target"] = 34963
    blend = [min(1.0, max(0.0, (p[1] - 0.6) / 1.2)) for p in strip]
    joints = w.add([(0, 1 if b > 0 else 0, 0, 0) for b in blend], "UNSIGNED_BYTE", 4)
    weights = w.add([(1.0 - b, b, 0.0, 0.0) for b in blend], "FLOAT", 4)
    bend_at = 1.2
    skin_joints = [len(nodes), len(nodes) + 1]
    nodes.append({"name": "root joint", "children": [len(nodes) + 1]})
    nodes.append({"name": "bending joint", "translation": [0.0, bend_at, 0.0]})
    s_lo = [min(p[i] for p in strip) for i in range(3)]
    s_hi = [max(p[i] for p in strip) for i in range(3)]
    skins = []
    for label, type_name, normalized in (("skinned reference", None, False), ("skinned SHORT", "SHORT", False),
                                         ("skinned UNSIGNED_SHORT normalized", "UNSIGNED_SHORT", True)):
        if type_name is None:
            scale, offset = 1.0, [0.0, 0.0, 0.0]
            position = w.add(strip, "FLOAT", 3, minmax=True)
        else:
            scale, offset, quantize = grid_of(type_name, normalized, s_lo, s_hi)
            position = w.add([quantize(p) for p in strip], type_name, 3, normalized, minmax=True)
        # inverse bind × dequantization (translate by offset, then scale), column-major.
        ibm = []
        for j, y in enumerate((0.0, bend_at)):
            ibm.append((scale, 0, 0, 0, 0, scale, 0, 0, 0, 0, scale, 0,
                        offset[0], offset[1] - y, offset[2], 1))
        skins.append({"name": label, "joints": skin_joints, "inverseBindMatrices": w.add(ibm, "FLOAT", 16)})
        meshes.append({"name": label, "primitives": [{
            "attributes": {"POSITION": position, "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": strip_indices, "material": material(label, textured=False)}]})
        nodes.append({"name": label, "mesh": len(meshes) - 1, "skin": len(skins) - 1})

    times = w.add([(0.0,), (1.0,), (2.0,)], "FLOAT", 1, minmax=True)
    keys = []
    for axis, angle in (((0, 0, 1), 0.0), ((0, 0, 1), 50.0), ((1, 0, 0), -35.0)):
        h = math.radians(angle) / 2
        keys.append(tuple(a * math.sin(h) for a in axis) + (math.cos(h),))
    rotations = w.add(keys, "FLOAT", 4)
    root_moves = w.add([(0.0, 0.0, 0.0), (0.3, 0.1, 0.0), (0.0, 0.2, -0.2)], "FLOAT", 3)

    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_quantized.py"},
        "extensionsUsed": ["KHR_mesh_quantization", "KHR_texture_transform"],
        "extensionsRequired": ["KHR_mesh_quantization"],
        "scene": 0,
        "scenes": [{"nodes": [i for i, n in enumerate(nodes) if n["name"] != "bending joint"]}],
        "nodes": nodes,
        "meshes": meshes,
        "skins": skins,
        "animations": [{"name": "bend", "samplers": [
            {"input": times, "output": rotations, "interpolation": "LINEAR"},
            {"input": times, "output": root_moves, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": skin_joints[1], "path": "rotation"}},
                         {"sampler": 1, "target": {"node": skin_joints[0], "path": "translation"}}]}],
        "materials": materials,
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728}],
        "images": [{"uri": "data:image/png;base64," + grey, "mimeType": "image/png"}],
        "accessors": w.accessors,
        "bufferViews": w.views,
        "buffers": [{"byteLength": len(w.data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(w.data)).decode()}],
    }
    with open(OUT, "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
