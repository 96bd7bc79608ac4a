#!/usr/bin/env python3
"""Writes TextureTransform.gltf: KHR_texture_transform and TEXCOORD_1 on every texture marrow draws.

Run: python3 tools/make_texture_transform.py   (writes into tests/assets/; no third-party packages)

Twelve 1.6 m quads facing +Z, 2 m apart, in three rows of four. Every texture is NEAREST and
REPEAT, so each point of a quad shows one texel, which tests/capture.rs predicts from this file's
JSON alone. TEXCOORD_0 runs (0, 0) at the top left to (1, 1) at the bottom right; TEXCOORD_1,
where a quad has it, is transposed and squeezed (u follows height, v follows width), so reading
the wrong set shows other texels.

Top row, unlit, the 4 x 4 palette on set 0: no transform (the control), offset, rotation,
non-uniform scale. Middle row, unlit: offset + rotation + scale at once; TEXCOORD_1 named by the
texture reference; TEXCOORD_1 chosen by the extension's texCoord over the reference's 0, with a
rotation; set 2, which marrow does not import (drawn as the grey factor). Bottom row, lit: an
emissive palette on set 1 over a black base; a metallic-roughness checker (rough dielectric and
rough metal) and a normal-map checker (flat, and facing inwards, which leaves only the ambient
light) on a white base, the normal map on set 1 by the extension's texCoord (its tangents are
generated from set 1); a mirroring scale on set 1, unlit.
"""
import base64
import json
import os
import struct
import sys

sys.dont_write_bytecode = True  # no __pycache__ beside the scripts
from make_materials import png  # noqa: E402

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets")

# sRGB texels of the palette, rows top to bottom: every two differ by 70 levels or more in some
# channel.
PALETTE = [[r, g, b, 255] for r in (40, 210) for g in (40, 210) for b in (30, 100, 170, 240)]
# Metallic-roughness checker: roughness in green, metalness in blue.
ROUGH = [0, 255, 0, 255]
METAL = [0, 255, 255, 255]
# Normal-map checker: flat, and pointing into the surface.
FLAT = [128, 128, 255, 255]
INWARDS = [128, 128, 0, 255]
GREY = [0.5, 0.5, 0.5, 1.0]


def checker(a, b):
    return [c for texel in (a, b, b, a) for c in texel]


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
    corners = [(-h, -h), (h, -h), (h, h), (-h, h)]
    position = add([c for x, y in corners for c in (x, y, 0.0)], "f", 4, "VEC3", 5126, 34962, ([-h, -h, 0], [h, h, 0]))
    normal = add([0, 0, 1] * 4, "f", 4, "VEC3", 5126, 34962)
    # Across (0 at the left) and up (0 at the bottom) of each corner.
    across_up = [(x / (2 * h) + 0.5, y / (2 * h) + 0.5) for x, y in corners]
    uv0 = add([c for a, u in across_up for c in (a, 1.0 - u)], "f", 4, "VEC2", 5126, 34962)
    uv1 = add([c for a, u in across_up for c in (0.1 + 0.8 * u, 0.3 + 0.6 * a)], "f", 4, "VEC2", 5126, 34962)
    indices = add([0, 1, 2, 0, 2, 3], "H", 6, "SCALAR", 5123, 34963)

    def transform(offset=None, rotation=None, scale=None, tex_coord=None):
        t = {}
        if offset is not None:
            t["offset"] = offset
        if rotation is not None:
            t["rotation"] = rotation
        if scale is not None:
            t["scale"] = scale
        if tex_coord is not None:
            t["texCoord"] = tex_coord
        return {"KHR_texture_transform": t}

    def unlit(name, texture_info):
        return {"name": name, "extensions": {"KHR_materials_unlit": {}},
                "pbrMetallicRoughness": {"baseColorFactor": GREY, "baseColorTexture": texture_info,
                                         "metallicFactor": 0.0, "roughnessFactor": 1.0}}

    palette, mr, normal_map = 0, 1, 2
    # (material, the texture coordinate sets its quad has)
    quads = [
        (unlit("identity", {"index": palette}), 1),
        (unlit("offset", {"index": palette, "extensions": transform(offset=[0.25, 0.5])}), 1),
        (unlit("rotation", {"index": palette, "extensions": transform(rotation=0.6)}), 1),
        (unlit("scale", {"index": palette, "extensions": transform(scale=[1.5, 0.75])}), 1),
        (unlit("offset, rotation, scale",
               {"index": palette, "extensions": transform(offset=[0.1, 0.3], rotation=1.0, scale=[1.25, 0.8])}), 1),
        (unlit("TEXCOORD_1", {"index": palette, "texCoord": 1}), 2),
        (unlit("texCoord override",
               {"index": palette, "texCoord": 0, "extensions": transform(offset=[0.2, 0.0], rotation=-0.4, tex_coord=1)}), 2),
        (unlit("TEXCOORD_2", {"index": palette, "texCoord": 2}), 3),
        ({"name": "emissive on TEXCOORD_1", "emissiveFactor": [1.0, 1.0, 1.0],
          "emissiveTexture": {"index": palette, "texCoord": 1,
                              "extensions": transform(offset=[0.3, 0.1], rotation=0.8, scale=[1.2, 1.2])},
          "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}, 2),
        ({"name": "metallic-roughness",
          "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 1.0, "roughnessFactor": 1.0,
                                   "metallicRoughnessTexture": {"index": mr, "extensions": transform(rotation=0.8, scale=[3.0, 1.5])}}}, 1),
        ({"name": "normal on TEXCOORD_1",
          "normalTexture": {"index": normal_map, "extensions": transform(offset=[0.1, 0.2], rotation=1.0, scale=[2.5, 1.0], tex_coord=1)},
          "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}, 2),
        (unlit("scale, TEXCOORD_1", {"index": palette, "texCoord": 1, "extensions": transform(scale=[-1.0, 1.5])}), 2),
    ]
    meshes, nodes, materials = [], [], []
    for q, (material, sets) in enumerate(quads):
        attributes = {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv0}
        if sets >= 2:
            attributes["TEXCOORD_1"] = uv1
        if sets >= 3:
            attributes["TEXCOORD_2"] = uv0
        materials.append(material)
        meshes.append({"name": material["name"], "primitives": [{"attributes": attributes, "indices": indices, "material": q}]})
        row, column = divmod(q, 4)
        nodes.append({"name": material["name"], "mesh": q, "translation": [-3.0 + 2.0 * column, 2.0 - 2.0 * row, 0.0]})

    images = [png(4, 4, [c for texel in PALETTE for c in texel]), png(2, 2, checker(ROUGH, METAL)),
              png(2, 2, checker(FLAT, INWARDS))]
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_texture_transform.py"},
        "extensionsUsed": ["KHR_materials_unlit", "KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497}],
        "textures": [{"source": i, "sampler": 0} for i in range(len(images))],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(i).decode()} for i in images],
        "buffers": [{"byteLength": len(buffer), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(os.path.join(HERE, "TextureTransform.gltf"), "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
