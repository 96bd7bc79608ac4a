#!/usr/bin/env python3
"""Writes CameraShot.gltf: a skinned red square seen by an animated perspective camera and a
still orthographic one, so a test knows where the square must appear in each.

Run: python3 tools/make_camera_shot.py   (writes into tests/assets/; no third-party packages)

Joints: "Base" at the origin and its child "Tip", 1 m up. The square (0.2 m, unlit red,
double-sided) is skinned wholly to Tip. One clip, "Slide", 1 s long, LINEAR: Tip moves from
(0, 1, 0) to (0.5, 1, 0) while node "Eye" (camera 0, "Perspective": yfov 0.8 rad, znear 0.1,
zfar 100, aspectRatio 1.5) moves from (0, 1, 4) to (-1, 1, 4), looking down -Z. Node "Flat"
(camera 1, "Orthographic": xmag 3, ymag 2, znear 0.1, zfar 100) stands still at (0, 1, 4), under
a parent node scaled by 2 (a camera's scale is left out).
"""
import base64
import json
import os
import struct

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "assets")


def main():
    buffer = bytearray()
    views, accessors = [], []

    def add(data, fmt, count, kind, component, target=None, minmax=None):
        while len(buffer) % 4:
            buffer.append(0)
        offset = len(buffer)
        buffer.extend(struct.pack("<" + fmt * len(data), *data))
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(buffer) - offset}
        if target:
            view["target"] = target
        views.append(view)
        accessor = {"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind}
        if minmax:
            accessor["min"], accessor["max"] = minmax
        accessors.append(accessor)
        return len(accessors) - 1

    h = 0.1
    corners = [-h, 1 - h, 0, h, 1 - h, 0, h, 1 + h, 0, -h, 1 + h, 0]
    position = add(corners, "f", 4, "VEC3", 5126, 34962, ([-h, 1 - h, 0], [h, 1 + h, 0]))
    normal = add([0, 0, 1] * 4, "f", 4, "VEC3", 5126, 34962)
    joints = add([1, 0, 0, 0] * 4, "B", 4, "VEC4", 5121, 34962)
    weights = add([1.0, 0.0, 0.0, 0.0] * 4, "f", 4, "VEC4", 5126, 34962)
    indices = add([0, 1, 2, 0, 2, 3], "H", 6, "SCALAR", 5123, 34963)
    identity = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    tip_inverse = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1]
    inverse_binds = add(identity + tip_inverse, "f", 2, "MAT4", 5126)
    times = add([0.0, 1.0], "f", 2, "SCALAR", 5126, None, ([0.0], [1.0]))
    tip_path = add([0, 1, 0, 0.5, 1, 0], "f", 2, "VEC3", 5126)
    eye_path = add([0, 1, 4, -1, 1, 4], "f", 2, "VEC3", 5126)
    nodes = [
        {"name": "Base", "children": [1]},
        {"name": "Tip", "translation": [0, 1, 0]},
        {"name": "Square", "mesh": 0, "skin": 0},
        {"name": "Eye", "camera": 0, "translation": [0, 1, 4]},
        {"name": "Scaled", "scale": [2, 2, 2], "children": [5]},
        {"name": "Flat", "camera": 1, "translation": [0, 0.5, 2]},
    ]
    gltf = {
        "asset": {"version": "2.0", "generator": "marrow tools/make_camera_shot.py"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"nodes": [0, 2, 3, 4]}],
        "nodes": nodes,
        "cameras": [
            {"name": "Perspective", "type": "perspective",
             "perspective": {"yfov": 0.8, "znear": 0.1, "zfar": 100.0, "aspectRatio": 1.5}},
            {"name": "Orthographic", "type": "orthographic",
             "orthographic": {"xmag": 3.0, "ymag": 2.0, "znear": 0.1, "zfar": 100.0}},
        ],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": inverse_binds, "skeleton": 0}],
        "meshes": [{"name": "square", "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": indices, "material": 0}]}],
        "materials": [{"name": "unlit red", "doubleSided": True, "extensions": {"KHR_materials_unlit": {}},
                       "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 1.0],
                                                "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "animations": [{"name": "Slide",
                        "samplers": [{"input": times, "output": tip_path, "interpolation": "LINEAR"},
                                     {"input": times, "output": eye_path, "interpolation": "LINEAR"}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}},
                                     {"sampler": 1, "target": {"node": 3, "path": "translation"}}]}],
        "buffers": [{"byteLength": len(buffer),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(os.path.join(HERE, "CameraShot.gltf"), "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
