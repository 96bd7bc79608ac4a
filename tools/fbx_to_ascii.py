"""Rewrites a binary FBX file as ASCII FBX, node for node and value for value.

    python3 tools/fbx_to_ascii.py INPUT.fbx OUTPUT.fbx

Blender's exporter writes binary FBX only and no FBX SDK is at hand, so the ASCII test file is
made from a binary one: every node, property and array of the binary file is written in
FBX's ASCII syntax (the one FBX SDK's "FBX 7.x ASCII" writer uses: `Name: props {` blocks,
arrays as `*N { a: ... }`, strings quoted with `&quot;` escapes, `Name::Class` object names
as `Class::Name`). Floats are written with 17 significant digits (float64) or 9 (float32), so
they parse back to the same values; the importer tests check that the two files read alike.
"""

import base64
import struct
import sys
import zlib

ARRAY_TYPES = {b"f": ("f", 4), b"d": ("d", 8), b"l": ("q", 8), b"i": ("i", 4), b"b": ("?", 1)}


class Reader:
    def __init__(self, data):
        self.data = data
        self.version = struct.unpack_from("<I", data, 23)[0]
        self.wide = self.version >= 7500

    def node(self, at):
        if self.wide:
            end, count, _, name_len = struct.unpack_from("<QQQB", self.data, at)
            at += 25
        else:
            end, count, _, name_len = struct.unpack_from("<IIIB", self.data, at)
            at += 13
        if end == 0:
            return None, at
        name = self.data[at : at + name_len].decode()
        at += name_len
        props = []
        for _ in range(count):
            code = self.data[at : at + 1]
            at += 1
            if code in b"Y":
                props.append(("Y", struct.unpack_from("<h", self.data, at)[0]))
                at += 2
            elif code == b"C":
                props.append(("C", self.data[at]))
                at += 1
            elif code == b"I":
                props.append(("I", struct.unpack_from("<i", self.data, at)[0]))
                at += 4
            elif code == b"F":
                props.append(("F", struct.unpack_from("<f", self.data, at)[0]))
                at += 4
            elif code == b"D":
                props.append(("D", struct.unpack_from("<d", self.data, at)[0]))
                at += 8
            elif code == b"L":
                props.append(("L", struct.unpack_from("<q", self.data, at)[0]))
                at += 8
            elif code in (b"S", b"R"):
                n = struct.unpack_from("<I", self.data, at)[0]
                at += 4
                props.append((code.decode(), self.data[at : at + n]))
                at += n
            elif code in ARRAY_TYPES:
                n, encoding, size = struct.unpack_from("<III", self.data, at)
                at += 12
                raw = self.data[at : at + size]
                at += size
                if encoding == 1:
                    raw = zlib.decompress(raw)
                fmt, width = ARRAY_TYPES[code]
                props.append((code.decode(), list(struct.unpack("<%d%s" % (n, fmt), raw[: n * width]))))
            else:
                raise ValueError(f"unknown property type {code!r} at byte {at - 1}")
        children = []
        while at < end:
            child, at = self.node(at)
            if child is None:
                break
            children.append(child)
        return (name, props, children), end


def number(kind, v):
    if kind in ("F", "f"):
        return "%.9g" % v
    if kind in ("D", "d"):
        return "%.17g" % v
    if kind in ("b", "C"):
        return "1" if v else "0"
    return str(int(v))


def string(raw):
    # Binary object names are "Name\x00\x01Class"; ASCII writes "Class::Name".
    if b"\x00\x01" in raw:
        name, cls = raw.split(b"\x00\x01", 1)
        raw = cls + b"::" + name
    text = raw.decode("utf-8", "replace")
    return '"' + text.replace("&", "&amp;").replace('"', "&quot;").replace("\n", "&lf;") + '"'


def write(node, depth, out):
    name, props, children = node
    pad = "\t" * depth
    arrays = [p for p in props if p[0] in "fdlib"]
    if arrays:
        kind, values = arrays[0]
        out.append(f"{pad}{name}: *{len(values)} {{\n")
        out.append(f"{pad}\ta: " + ",".join(number(kind, v) for v in values) + "\n")
        out.append(f"{pad}}}\n")
        return
    parts = []
    for kind, value in props:
        if kind == "S":
            parts.append(string(value))
        elif kind == "R":
            # Raw bytes (embedded images) are base64 in ASCII FBX.
            parts.append('"' + base64.b64encode(value).decode() + '"')
        else:
            parts.append(number(kind, value))
    line = f"{pad}{name}: " + ", ".join(parts)
    if children or not props:
        out.append(line.rstrip() + " {\n")
        for child in children:
            write(child, depth + 1, out)
        out.append(f"{pad}}}\n")
    else:
        out.append(line + "\n")


def main():
    source, target = sys.argv[1:3]
    data = open(source, "rb").read()
    if not data.startswith(b"Kaydara FBX Binary  \x00"):
        sys.exit(f"{source}: not a binary FBX file")
    reader = Reader(data)
    at = 27
    nodes = []
    while True:
        node, at = reader.node(at)
        if node is None:
            break
        nodes.append(node)
    out = [f"; FBX {reader.version // 1000}.{reader.version % 1000 // 100}.0 project file\n",
           f"; Converted from binary by tools/fbx_to_ascii.py\n\n"]
    for node in nodes:
        write(node, 0, out)
    open(target, "w", newline="\n").write("".join(out))


if __name__ == "__main__":
    main()
