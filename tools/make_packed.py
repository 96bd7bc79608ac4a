#!/usr/bin/env python3
"""Writes the gltfpack copies of sample models that the quantization and meshopt tests read.

Each copy is what gltfpack 1.3 writes from a model in tests/assets with the options below:
KHR_mesh_quantization (positions, normals and texture coordinates in 8/16-bit integers, the
dequantization in node transforms or, for skins, in the inverse bind matrices) and
EXT_meshopt_compression / KHR_meshopt_compression (every buffer view compressed, with the
octahedral, quaternion and exponential filters under -cc). Animations keep their key times
(-af 0) and 16-bit rotations (-ar 16), so the quantization error is the vertex data's.

Before packing, every image is replaced by one 4x4 grey PNG, so the copies stay small; that is
the only change to the source, and the copies inherit its licence.

    npm install --prefix /tmp/gp gltfpack
    GLTFPACK=/tmp/gp/node_modules/.bin/gltfpack python3 tools/make_packed.py
"""
import base64
import json
import os
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
ASSETS = os.path.join(ROOT, "tests", "assets")

COMMON = ["-af", "0", "-ar", "16"]
COPIES = [
    # (source, output, gltfpack options)
    ("CesiumMan/glTF-Binary/CesiumMan.glb", "CesiumMan/glTF-Packed/CesiumMan_Quantized.glb",
     ["-vp", "14", "-vn", "16", "-vt", "12"]),
    ("CesiumMan/glTF-Binary/CesiumMan.glb", "CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb",
     ["-cc", "-vp", "14", "-vn", "8", "-vt", "12"]),
    ("CesiumMan/glTF-Binary/CesiumMan.glb", "CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb",
     ["-cc", "-ce", "khr", "-vpn", "-vp", "16", "-vn", "8", "-vt", "12"]),
    ("BoxAnimated/glTF-Embedded/BoxAnimated.gltf", "BoxAnimated/glTF-Packed/BoxAnimated_Meshopt.glb",
     ["-c", "-cf", "-vp", "12"]),
    ("SimpleMorph/glTF/SimpleMorph.gltf", "SimpleMorph/glTF-Packed/SimpleMorph_Meshopt.glb",
     ["-cc", "-vp", "14"]),
]


def grey_png():
    """A 4x4 opaque mid-grey RGB PNG."""
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))
    rows = b"".join(b"\x00" + b"\x80" * 12 for _ in range(4))
    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", 4, 4, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows))
            + chunk(b"IEND", b""))


def read_gltf(path):
    """The JSON and each buffer's bytes of a .gltf (external or data-URI buffers) or .glb."""
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        json_len = struct.unpack_from("<I", data, 12)[0]
        gltf = json.loads(data[20:20 + json_len])
        rest = data[20 + json_len:]
        bin_len = struct.unpack_from("<I", rest, 0)[0] if rest else 0
        blobs = [rest[8:8 + bin_len]]
        return gltf, blobs
    gltf = json.loads(data)
    blobs = []
    for buffer in gltf.get("buffers", []):
        uri = buffer["uri"]
        if uri.startswith("data:"):
            blobs.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            blobs.append(open(os.path.join(os.path.dirname(path), uri), "rb").read())
    return gltf, blobs


def with_grey_images(path, out):
    """Writes `path` as a self-contained .gltf with every image the grey PNG."""
    gltf, blobs = read_gltf(path)
    uri = "data:image/png;base64," + base64.b64encode(grey_png()).decode()
    for image in gltf.get("images", []):
        image.pop("bufferView", None)
        image["mimeType"] = "image/png"
        image["uri"] = uri
    for buffer, blob in zip(gltf.get("buffers", []), blobs):
        buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    with open(out, "w") as f:
        json.dump(gltf, f)


def main():
    gltfpack = os.environ.get("GLTFPACK", "gltfpack")
    version = subprocess.run([gltfpack, "-v"], capture_output=True, text=True).stdout.strip()
    if not version.startswith("gltfpack 1.3"):
        sys.exit(f"need gltfpack 1.3 (GLTFPACK={gltfpack} says {version!r})")
    with tempfile.TemporaryDirectory() as tmp:
        for source, output, options in COPIES:
            staged = os.path.join(tmp, os.path.basename(source) + ".gltf")
            with_grey_images(os.path.join(ASSETS, source), staged)
            target = os.path.join(ASSETS, output)
            os.makedirs(os.path.dirname(target), exist_ok=True)
            command = [gltfpack, "-i", staged, "-o", target] + options + COMMON
            subprocess.run(command, check=True, capture_output=True)
            print(f"{output}: gltfpack {' '.join(options + COMMON)}")


if __name__ == "__main__":
    main()
