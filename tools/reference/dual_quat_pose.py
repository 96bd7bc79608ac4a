#!/usr/bin/env python3
"""Dual-quaternion skinning of a glTF file, written from Kavan et al. 2008 independently of
marrow's code, for the tests of `pose --skinning-method dual-quaternion`.

Run: python3 tools/reference/dual_quat_pose.py tests/assets/CandyWrapper.gltf tests/reference/dual_quat/CandyWrapper.json

Reads a .gltf with a data-URI buffer, one skinned mesh, float weights and LINEAR clips (what
tools/make_candy_wrapper.py writes); samples every clip at five times; per joint splits the
skinning matrix into a rotation (its normalised columns: the joints scale without shear) and
translation as a unit dual quaternion, and the scale left over; blends the scales linearly and
the dual quaternions with the sign of each chosen against the vertex's first influence, and
writes every vertex's position. Plain Python 3.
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
    start = view["byteOffset"] + a.get("byteOffset", 0)
    step = struct.calcsize(fmt) * width
    return [struct.unpack_from(f"<{width}{fmt}", buffer, start + i * step) for i in range(a["count"])]


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + bw * ax + ay * bz - az * by,
            aw * by + bw * ay + az * bx - ax * bz,
            aw * bz + bw * az + ax * by - ay * bx,
            aw * bw - ax * bx - ay * by - az * bz)


def qrotate(q, v):
    x, y, z, w = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def slerp(a, b, u):
    d = sum(x * y for x, y in zip(a, b))
    if d < 0:
        b, d = tuple(-x for x in b), -d
    if d > 0.9995:
        r = tuple(x + (y - x) * u for x, y in zip(a, b))
    else:
        th = math.acos(d)
        s = math.sin(th)
        r = tuple((math.sin((1 - u) * th) * x + math.sin(u * th) * y) / s for x, y in zip(a, b))
    n = math.sqrt(sum(x * x for x in r))
    return tuple(x / n for x in r)


def trs(t, q, s):
    x, y, z, w = q
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0, 0, 0, 1]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def quat_from_rotation(m):
    # Shepperd's method on a proper rotation matrix.
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    i = max(range(3), key=lambda k: m[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k]) * 2
    q = [0.0] * 4
    q[i] = 0.25 * s
    q[j] = (m[j][i] + m[i][j]) / s
    q[k] = (m[k][i] + m[i][k]) / s
    q[3] = (m[k][j] - m[j][k]) / s
    return tuple(q)


def main():
    source, target = sys.argv[1], sys.argv[2]
    gltf = json.load(open(source))
    buffer = base64.b64decode(gltf["buffers"][0]["uri"].split(",", 1)[1])
    prim = gltf["meshes"][0]["primitives"][0]
    positions = read(gltf, buffer, prim["attributes"]["POSITION"])
    joints = read(gltf, buffer, prim["attributes"]["JOINTS_0"])
    weights = read(gltf, buffer, prim["attributes"]["WEIGHTS_0"])
    skin = gltf["skins"][0]
    ibms = [[[m[c * 4 + r] for c in range(4)] for r in range(4)] for m in read(gltf, buffer, skin["inverseBindMatrices"])]
    nodes = gltf["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    samples = []
    for c, anim in enumerate(gltf["animations"]):
        for time in (0.0, 0.25, 0.5, 0.75, 1.0):
            local = {i: [list(n.get("translation", (0, 0, 0))), tuple(n.get("rotation", (0, 0, 0, 1))), list(n.get("scale", (1, 1, 1)))] for i, n in enumerate(nodes)}
            for ch in anim["channels"]:
                sampler = anim["samplers"][ch["sampler"]]
                times = [t[0] for t in read(gltf, buffer, sampler["input"])]
                values = read(gltf, buffer, sampler["output"])
                k = max(i for i, t in enumerate(times) if t <= time) if time > times[0] else 0
                k = min(k, len(times) - 2)
                u = min(max((time - times[k]) / (times[k + 1] - times[k]), 0.0), 1.0)
                path = ch["target"]["path"]
                node = ch["target"]["node"]
                if path == "rotation":
                    local[node][1] = slerp(values[k], values[k + 1], u)
                else:
                    local[node][0 if path == "translation" else 2] = [a + (b - a) * u for a, b in zip(values[k], values[k + 1])]

            def world(i):
                m = trs(*local[i])
                return matmul(world(parent[i]), m) if i in parent else m

            palette = [matmul(world(j), ibms[n]) for n, j in enumerate(skin["joints"])]
            split = []
            for m in palette:
                cols = [[m[r][c] for r in range(3)] for c in range(3)]
                lengths = [math.sqrt(sum(x * x for x in col)) for col in cols]
                rot = [[cols[c][r] / lengths[c] for c in range(3)] for r in range(3)]
                q = quat_from_rotation(rot)
                t = (m[0][3], m[1][3], m[2][3])
                dual = tuple(0.5 * x for x in qmul((t[0], t[1], t[2], 0.0), q))
                # What is left after the rotation: Rᵀ A.
                scale = [[sum(rot[k][r] * m[k][c] for k in range(3)) for c in range(3)] for r in range(3)]
                split.append((q, dual, scale))
            out = []
            for v, p in enumerate(positions):
                real, dual, scale = [0.0] * 4, [0.0] * 4, [[0.0] * 3 for _ in range(3)]
                first = None
                for j, w in zip(joints[v], weights[v]):
                    if w == 0:
                        continue
                    q, d, s = split[j]
                    first = first or q
                    sign = -1.0 if sum(a * b for a, b in zip(first, q)) < 0 else 1.0
                    real = [a + sign * w * b for a, b in zip(real, q)]
                    dual = [a + sign * w * b for a, b in zip(dual, d)]
                    scale = [[scale[r][c] + w * s[r][c] for c in range(3)] for r in range(3)]
                n = math.sqrt(sum(x * x for x in real))
                real = tuple(x / n for x in real)
                dual = tuple(x / n for x in dual)
                tq = qmul(dual, (-real[0], -real[1], -real[2], real[3]))
                scaled = [sum(scale[r][c] * p[c] for c in range(3)) for r in range(3)]
                moved = qrotate(real, scaled)
                out.append([round(moved[i] + 2 * tq[i], 9) for i in range(3)])
            samples.append({"clip": c, "time": time, "positions": out})
    os.makedirs(os.path.dirname(target), exist_ok=True)
    with open(target, "w") as f:
        json.dump({"model": os.path.basename(source), "generator": "tools/reference/dual_quat_pose.py", "samples": samples}, f)
        f.write("\n")
    print(f"{target}: {len(samples)} samples")


if __name__ == "__main__":
    main()
