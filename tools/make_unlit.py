#!/usr/bin/env python3
"""Writes Unlit.gltf: the same surfaces drawn with KHR_materials_unlit and lit, side by side.

Run: python3 tools/make_unlit.py   (writes into tests/assets/; no third-party packages)

Two rows of four 1.6 m quads, 2 m apart: the top row unlit, the bottom row lit with the same
base colour. In each row, from the left: facing +Z, turned 50 degrees about +Y, tilted 40
degrees towards -Y, and facing +Z with a 2 x 2 texture (NEAREST, one colour a quadrant).
The unlit orange material also has an emissive factor, which an unlit material ignores.
"""
import base64
import json
import math
import os
import struct
import sys

sys.dont_write_bytecode = True  # no __pycache__ beside the scripts
from make_materials import png  # noqa: E402

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets")

# sRGB texels, rows top to bottom: the quadrant of the quad each covers (v grows downwards).
TEXELS = [[200, 40, 40, 255], [40, 200, 40, 255], [40, 40, 200, 255], [180, 180, 180, 255]]
ORANGE = [0.8, 0.3, 0.1, 1.0]
TINT = [1.0, 0.8, 0.6, 1.0]


def quaternion(axis, degrees):
    s = math.sin(math.radians(degrees) / 2)
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(math.radians(degrees) / 2)]


def main():
    buffer = bytearray()
    views, accessors = [], []

    def add(data, fmt, count, kind, component, target, minmax=None):
        while len(buffer) % 4:
            buffer.append(0)
        offset = len(buffer)
        buffer.extend(struct.pack("<" + fmt * len(data), *data))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(buffer) - offset, "target": target})
        accessor = {"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind}
        if minmax:
            accessor["min"], accessor["max"] = minmax
        accessors.append(accessor)
        return len(accessors) - 1

    h = 0.8
    position = add([-h, -h, 0, h, -h, 0, h, h, 0, -h, h, 0], "f", 4, "VEC3", 5126, 34962, ([-h, -h, 0], [h, h, 0]))
    normal = add([0, 0, 1] * 4, "f", 4, "VEC3", 5126, 34962)
    uv = add([0, 1, 1, 1, 1, 0, 0, 0], "f", 4, "VEC2", 5126, 34962)
    indices = add([0, 1, 2, 0, 2, 3], "H", 6, "SCALAR", 5123, 34963)
    meshes = [
        {"name": f"quad, {name}", "primitives": [{"attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv},
                                                   "indices": indices, "material": m}]}
        for m, name in enumerate(["unlit orange", "lit orange", "unlit texture", "lit texture"])
    ]
    turns = [None, quaternion([0, 1, 0], 50), quaternion([1, 0, 0], 40), None]
    nodes = []
    for row, (y, solid, textured) in enumerate([(1.0, 0, 2), (-1.0, 1, 3)]):
        for column, turn in enumerate(turns):
            node = {"name": f"{'unlit' if row == 0 else 'lit'} {column}", "mesh": textured if column == 3 else solid,
                    "translation": [-3.0 + 2.0 * column, y, 0.0]}
            if turn:
                node["rotation"] = turn
            nodes.append(node)
    unlit = {"KHR_materials_unlit": {}}
    texels = [c for texel in TEXELS for c in texel]
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_unlit.py"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [
            {"name": "unlit orange", "emissiveFactor": [0.0, 0.4, 0.6], "extensions": unlit,
             "pbrMetallicRoughness": {"baseColorFactor": ORANGE, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
            {"name": "lit orange", "pbrMetallicRoughness": {"baseColorFactor": ORANGE, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
            {"name": "unlit texture", "extensions": unlit,
             "pbrMetallicRoughness": {"baseColorFactor": TINT, "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
            {"name": "lit texture",
             "pbrMetallicRoughness": {"baseColorFactor": TINT, "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
        ],
        "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071}],
        "textures": [{"source": 0, "sampler": 0}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(png(2, 2, texels)).decode()}],
        "buffers": [{"byteLength": len(buffer), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(os.path.join(HERE, "Unlit.gltf"), "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
