#!/usr/bin/env python3
# Rewrites a skinned glTF binary (.glb) in other axes, as a modelling tool
# that keeps another convention would have written it: every vertex, normal,
# root node and inverse bind matrix turned by the rotation R that takes glTF's
# fish axes (snout +z, up +y; docs/model.md) to the given ones. Independent of
# fishmocap's own glTF code, so that a test of `--model-forward/--model-up`
# does not check fishmocap against itself.
#
#   rewrite_gltf_axes.py IN.glb OUT.glb --forward +x --up +z
#
# What is turned (p' = R p): POSITION and NORMAL accessors of every mesh
# primitive (their min/max too), the translation and rotation of the scene's
# root nodes, and each skin's inverse bind matrices (IBM' = IBM R^-1, so that
# joint_world' IBM' p' = R joint_world IBM p). Accessors must be tightly
# packed float32 without sparse storage (as fishmocap and most exporters
# write them); anything else is refused.
import argparse
import json
import struct
import sys

AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
COMPONENTS = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}
FLOAT = 5126


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotation(forward, up):
    """R as rows: R e_z = forward, R e_y = up, R e_x = up x forward."""
    f, u = AXES[forward], AXES[up]
    if abs(sum(a * b for a, b in zip(f, u))) > 0:
        raise SystemExit("forward %s and up %s are not perpendicular" % (forward, up))
    x = cross(u, f)
    columns = (x, u, f)
    return [[columns[c][r] for c in range(3)] for r in range(3)]


def apply(r, v):
    return [sum(r[i][k] * v[k] for k in range(3)) for i in range(3)]


def quaternion_of(r):
    """Unit quaternion (x, y, z, w) of a signed permutation rotation matrix."""
    trace = r[0][0] + r[1][1] + r[2][2]
    if trace > -0.99:
        w = (1.0 + trace) ** 0.5 / 2.0
        return [(r[2][1] - r[1][2]) / (4 * w), (r[0][2] - r[2][0]) / (4 * w), (r[1][0] - r[0][1]) / (4 * w), w]
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = (1.0 + r[i][i] - r[j][j] - r[k][k]) ** 0.5 * 2.0
    q = [0.0, 0.0, 0.0, (r[k][j] - r[j][k]) / s]
    q[i] = s / 4.0
    q[j] = (r[j][i] + r[i][j]) / s
    q[k] = (r[k][i] + r[i][k]) / s
    return q


def quaternion_product(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--forward", required=True, choices=sorted(AXES))
    parser.add_argument("--up", required=True, choices=sorted(AXES))
    args = parser.parse_args()
    r = rotation(args.forward, args.up)

    data = open(args.input, "rb").read()
    magic, version, _ = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF" or version != 2:
        raise SystemExit("%s: not a glTF 2 binary" % args.input)
    json_length, json_type = struct.unpack_from("<II", data, 12)
    gltf = json.loads(data[20:20 + json_length])
    offset = 20 + json_length
    bin_length, bin_type = struct.unpack_from("<II", data, offset)
    if json_type != 0x4E4F534A or bin_type != 0x004E4942:
        raise SystemExit("%s: expected a JSON chunk and then a BIN chunk" % args.input)
    binary = bytearray(data[offset + 8:offset + 8 + bin_length])

    def floats(index):
        accessor = gltf["accessors"][index]
        if accessor.get("componentType") != FLOAT or "sparse" in accessor:
            raise SystemExit("%s: accessor %d is not dense float32" % (args.input, index))
        view = gltf["bufferViews"][accessor["bufferView"]]
        width = COMPONENTS[accessor["type"]]
        if view.get("byteStride", 4 * width) != 4 * width:
            raise SystemExit("%s: accessor %d is interleaved" % (args.input, index))
        start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
        return accessor, start, width

    def turn_vectors(index):
        accessor, start, _ = floats(index)
        lows, highs = [float("inf")] * 3, [float("-inf")] * 3
        for i in range(accessor["count"]):
            at = start + 12 * i
            v = apply(r, struct.unpack_from("<3f", binary, at))
            struct.pack_into("<3f", binary, at, *v)
            stored = struct.unpack_from("<3f", binary, at)
            lows = [min(a, b) for a, b in zip(lows, stored)]
            highs = [max(a, b) for a, b in zip(highs, stored)]
        if "min" in accessor:
            accessor["min"], accessor["max"] = lows, highs

    turned = set()
    for mesh in gltf.get("meshes", []):
        for primitive in mesh["primitives"]:
            for attribute in ("POSITION", "NORMAL"):
                index = primitive["attributes"].get(attribute)
                if index is not None and index not in turned:
                    turn_vectors(index)
                    turned.add(index)
            if primitive.get("targets"):
                raise SystemExit("%s: morph targets are not supported" % args.input)

    # Inverse bind matrices (column-major 4x4): IBM' = IBM R^-1, R^-1 = R^T.
    for skin in gltf.get("skins", []):
        accessor, start, _ = floats(skin["inverseBindMatrices"])
        for i in range(accessor["count"]):
            at = start + 64 * i
            m = struct.unpack_from("<16f", binary, at)
            columns = [list(m[4 * c:4 * c + 4]) for c in range(4)]
            # Column c of IBM R^T is sum_k IBM[:, k] R^T[k, c] = sum_k IBM[:, k] R[c][k].
            new_columns = [[sum(columns[k][row] * r[c][k] for k in range(3)) for row in range(4)] for c in range(3)]
            new_columns.append(columns[3])
            struct.pack_into("<16f", binary, at, *[value for column in new_columns for value in column])

    # The scene's root nodes: T' = R T.
    q = quaternion_of(r)
    roots = set()
    for scene in gltf.get("scenes", []):
        roots.update(scene.get("nodes", []))
    for index in roots:
        node = gltf["nodes"][index]
        if "matrix" in node:
            raise SystemExit("%s: node %d has a matrix; only translation/rotation/scale is supported" %
                             (args.input, index))
        node["translation"] = apply(r, node.get("translation", [0.0, 0.0, 0.0]))
        node["rotation"] = quaternion_product(q, node.get("rotation", [0.0, 0.0, 0.0, 1.0]))
        scale = node.get("scale", [1.0, 1.0, 1.0])
        if len(set(scale)) != 1:
            raise SystemExit("%s: node %d has a non-uniform scale" % (args.input, index))

    text = json.dumps(gltf, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    with open(args.output, "wb") as out:
        out.write(struct.pack("<4sII", b"glTF", 2, total))
        out.write(struct.pack("<II", len(text), 0x4E4F534A) + text)
        out.write(struct.pack("<II", len(binary), 0x004E4942) + binary)


if __name__ == "__main__":
    sys.exit(main())
