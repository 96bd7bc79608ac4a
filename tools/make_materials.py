#!/usr/bin/env python3
"""Writes Materials.gltf and Materials_checker.png: quads that exercise the material path.

Run: python3 tools/make_materials.py   (writes into tests/assets/; no third-party packages)

- a floor with a checker texture from an external PNG file, NEAREST filtering and REPEAT
  wrapping (its texture coordinates run 0..4);
- an alpha MASK quad whose embedded (data URI) RGBA texture is a ring: alpha 255 inside the
  ring, 0 elsewhere, cutoff 0.5;
- two overlapping BLEND quads (red, then blue in front, both half transparent) listed far one
  last, so drawing them in file order would be wrong;
- an emissive quad: a green emissive factor with KHR_materials_emissive_strength 4 (so the
  glow saturates) on a black base colour;
- a double-sided quad facing away from the camera;
- a normal-mapped quad (a grid of domes) without TANGENT, so tangents are generated.
"""
import base64
import json
import os
import struct
import zlib

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets")


def png(width, height, pixels):
    """RGBA8 rows -> PNG bytes."""
    raw = b"".join(b"\x00" + bytes(pixels[y * width * 4:(y + 1) * width * 4]) for y in range(height))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def checker():
    n = 8
    pixels = []
    for y in range(n):
        for x in range(n):
            light = (x // 4 + y // 4) % 2 == 0
            pixels += [230, 230, 230, 255] if light else [40, 60, 140, 255]
    return png(n, n, pixels)


def ring():
    n = 32
    pixels = []
    for y in range(n):
        for x in range(n):
            d = ((x + 0.5 - n / 2) ** 2 + (y + 0.5 - n / 2) ** 2) ** 0.5
            inside = n * 0.25 < d < n * 0.45
            pixels += [250, 200, 40, 255 if inside else 0]
    return png(n, n, pixels)


def domes():
    """A tangent-space normal map of 4 x 4 domes."""
    n = 64
    pixels = []
    for y in range(n):
        for x in range(n):
            cx, cy = (x % 16) - 7.5, (y % 16) - 7.5
            r2 = (cx * cx + cy * cy) / 56.0
            if r2 < 1:
                # +y is the bitangent, cross(normal, tangent) * w: towards growing v, down the
                # image, as the Khronos sample viewer reads glTF normal maps.
                nx, ny = cx / 7.5 * 0.7, cy / 7.5 * 0.7
            else:
                nx, ny = 0.0, 0.0
            nz = max(0.0, 1 - nx * nx - ny * ny) ** 0.5
            pixels += [round((nx * 0.5 + 0.5) * 255), round((ny * 0.5 + 0.5) * 255), round((nz * 0.5 + 0.5) * 255), 255]
    return png(n, n, pixels)


def main():
    buffer = bytearray()
    views, accessors = [], []

    def add(data, fmt, count, kind, component, target, minmax=None):
        while len(buffer) % 4:
            buffer.append(0)
        offset = len(buffer)
        buffer.extend(struct.pack("<" + fmt * (len(data)), *data))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(buffer) - offset, "target": target})
        accessor = {"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind}
        if minmax:
            accessor["min"], accessor["max"] = minmax
        accessors.append(accessor)
        return len(accessors) - 1

    meshes = []

    def quad(corner, u_axis, v_axis, uv_scale, material):
        cx, cy, cz = corner
        ps = []
        for (a, b) in [(0, 0), (1, 0), (1, 1), (0, 1)]:
            ps.append([cx + a * u_axis[0] + b * v_axis[0], cy + a * u_axis[1] + b * v_axis[1], cz + a * u_axis[2] + b * v_axis[2]])
        nx = u_axis[1] * v_axis[2] - u_axis[2] * v_axis[1]
        ny = u_axis[2] * v_axis[0] - u_axis[0] * v_axis[2]
        nz = u_axis[0] * v_axis[1] - u_axis[1] * v_axis[0]
        length = (nx * nx + ny * ny + nz * nz) ** 0.5
        normal = [nx / length, ny / length, nz / length]
        flat = [c for p in ps for c in p]
        lo = [min(p[i] for p in ps) for i in range(3)]
        hi = [max(p[i] for p in ps) for i in range(3)]
        position = add(flat, "f", 4, "VEC3", 5126, 34962, (lo, hi))
        normals = add(normal * 4, "f", 4, "VEC3", 5126, 34962)
        uvs = add([0, uv_scale, uv_scale, uv_scale, uv_scale, 0, 0, 0], "f", 4, "VEC2", 5126, 34962)
        indices = add([0, 1, 2, 0, 2, 3], "H", 6, "SCALAR", 5123, 34963)
        meshes.append({"primitives": [{"attributes": {"POSITION": position, "NORMAL": normals, "TEXCOORD_0": uvs},
                                       "indices": indices, "material": material}]})
        return len(meshes) - 1

    floor = quad([-3, 0, 3], [6, 0, 0], [0, 0, -6], 4, 0)
    mask = quad([-2.5, 0.2, 0], [2, 0, 0], [0, 2, 0], 1, 1)
    blue = quad([0.6, 0.3, 0.6], [1.6, 0, 0], [0, 1.6, 0], 1, 3)
    red = quad([0.0, 0.0, 0.0], [1.6, 0, 0], [0, 1.6, 0], 1, 2)
    glow = quad([-0.6, 2.4, -0.5], [1.2, 0, 0], [0, 0.6, 0], 1, 4)
    back = quad([2.8, 0.2, -1.0], [0, 0, -1.4], [0, 1.4, 0], 1, 5)
    bumps = quad([-2.9, 0.01, 2.9], [2.2, 0, 0], [0, 0, -2.2], 1, 6)
    # The nearer BLEND quad (blue) comes first in the file, the farther (red) after it.
    order = [floor, mask, blue, red, glow, back, bumps]
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_materials.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(order)))}],
        "nodes": [{"mesh": m} for m in order],
        "meshes": meshes,
        "materials": [
            {"name": "checker floor", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
            {"name": "ring mask", "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": True,
             "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "metallicFactor": 0.0}},
            {"name": "red glass", "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.1, 0.1, 0.5], "metallicFactor": 0.0}},
            {"name": "blue glass", "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 1, 0.5], "metallicFactor": 0.0}},
            {"name": "green glow", "emissiveFactor": [0.1, 0.5, 0.1], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
             "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0}},
            {"name": "two-sided", "doubleSided": True, "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.1, 1], "metallicFactor": 0.0}},
            {"name": "domes", "normalTexture": {"index": 2, "scale": 1.0},
             "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0.0, "roughnessFactor": 0.5}},
        ],
        "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497}, {}],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 1}, {"source": 2, "sampler": 1}],
        "images": [
            {"uri": "Materials_checker.png"},
            {"uri": "data:image/png;base64," + base64.b64encode(ring()).decode()},
            {"uri": "data:image/png;base64," + base64.b64encode(domes()).decode()},
        ],
        "buffers": [{"byteLength": len(buffer), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(os.path.join(HERE, "Materials_checker.png"), "wb") as f:
        f.write(checker())
    with open(os.path.join(HERE, "Materials.gltf"), "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
