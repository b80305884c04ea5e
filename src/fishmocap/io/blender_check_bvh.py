# Checks a `fishmocap export bvh` file in Blender: imports it headless and
# compares the armature joint positions with joints.csv (docs/exports.md,
# bvh_writer.h).
#
#   blender -b --factory-startup --python-exit-code 1 \
#       --python blender_check_bvh.py -- ANIM.bvh JOINTS_CSV [--fish ID] [--tol 1e-4] [--frames N]
#
# Frames and axes:
#   - The BVH frame is Y up: (X, Y, Z)_bvh = (x, z, -y) of the tank frame.
#     Blender's importer with its defaults (axis_forward -Z, axis_up Y) maps
#     it to Blender's Z up: (X, Y, Z)_blender = (X, -Z, Y)_bvh. Together the
#     Blender world frame is the tank frame, (x, y, z) = (X, Y, Z)_blender.
#   - A joint's position is its pose bone's head in world coordinates,
#     armature.matrix_world @ pose_bone.head.
#   - The file holds one fish (--fish, by default the lowest id in joints.csv,
#     as the exporter chooses), one motion frame per video frame from the
#     track's first frame f0. The importer (frame_start 1, no fps scaling)
#     keys motion frame i at Blender frame 1 + i, so fishmocap frame f is
#     Blender frame 1 + f - f0.
# Exits 0 when every compared joint is within --tol metres, 1 when not or on
# a malformed input, and 77 when bpy or the BVH importer is unavailable.
import argparse
import csv
import math
import sys

SKIP = 77


def parse_args():
    # Inside blender the script's arguments follow "--"; under plain python, sys.argv[1:].
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    parser = argparse.ArgumentParser(prog="blender_check_bvh.py")
    parser.add_argument("bvh")
    parser.add_argument("joints_csv")
    parser.add_argument("--fish", default=None, help="fish id in joints.csv (default: the lowest)")
    parser.add_argument("--tol", type=float, default=1e-4, help="metres")
    parser.add_argument("--frames", type=int, default=0,
                        help="compare this many evenly spaced frames (0: all)")
    return parser.parse_args(argv)


def read_joints(path):
    """{(fish, frame): {joint: (x, y, z)}} from joints.csv."""
    joints = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["fish"], int(row["frame"]))
            joints.setdefault(key, {})[row["joint"]] = (float(row["x"]), float(row["y"]), float(row["z"]))
    if not joints:
        raise SystemExit("%s: no joint rows" % path)
    return joints


def fish_order(fish):
    return (0, int(fish), fish) if fish.lstrip("-").isdigit() else (1, 0, fish)


def sample(frames, count):
    if count <= 0 or count >= len(frames):
        return frames
    return sorted({frames[round(i * (len(frames) - 1) / (count - 1))] for i in range(count)}) if count > 1 else frames[:1]


def main():
    args = parse_args()
    try:
        import bpy
    except ImportError:
        print("blender_check_bvh: bpy is not available (run inside blender)")
        return SKIP
    try:
        bpy.ops.import_anim.bvh.get_rna_type()
    except (AttributeError, KeyError):
        print("blender_check_bvh: Blender has no BVH importer (io_anim_bvh)")
        return SKIP

    # Blender 3.4's importer opens the file with mode 'rU', which Python 3.11
    # rejects (Debian bookworm's blender 3.4.1 runs on Python 3.11; later
    # Blender releases open it with 'r'). Give that module an open() without 'U'.
    import builtins
    import io_anim_bvh.import_bvh as import_bvh
    if not hasattr(import_bvh, "open"):
        def open_without_u(file, mode="r", *rest, **options):
            return builtins.open(file, mode.replace("U", ""), *rest, **options)
        import_bvh.open = open_without_u

    expected = read_joints(args.joints_csv)
    fish = args.fish if args.fish is not None else min({f for f, _ in expected}, key=fish_order)
    frames = sorted(frame for f, frame in expected if f == fish)
    if not frames:
        raise SystemExit("%s has no rows for fish %s" % (args.joints_csv, fish))
    first = frames[0]

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    result = bpy.ops.import_anim.bvh(filepath=args.bvh, target="ARMATURE", frame_start=1,
                                     use_fps_scale=False, rotate_mode="NATIVE",
                                     axis_forward="-Z", axis_up="Y")
    if "FINISHED" not in result:
        raise SystemExit("import of %s failed: %s" % (args.bvh, result))
    armatures = [obj for obj in scene.objects if obj.type == "ARMATURE"]
    if len(armatures) != 1:
        raise SystemExit("expected one armature, found %d" % len(armatures))
    arm = armatures[0]
    bones = arm.pose.bones
    last_key = int(round(arm.animation_data.action.frame_range[1]))
    if last_key != 1 + frames[-1] - first:
        raise SystemExit("the BVH has keys up to Blender frame %d, joints.csv needs %d (frames %d..%d)" %
                         (last_key, 1 + frames[-1] - first, first, frames[-1]))

    worst = (0.0, None)
    compared = 0
    frames = sample(frames, args.frames)
    for frame in frames:
        scene.frame_set(1 + frame - first)
        for joint, xyz in expected[(fish, frame)].items():
            bone = bones.get(joint)
            if bone is None:
                raise SystemExit("armature %s has no bone %s" % (arm.name, joint))
            head = arm.matrix_world @ bone.head
            error = math.dist(head, xyz)
            compared += 1
            if error > worst[0] or worst[1] is None:
                worst = (error, (frame, joint, tuple(head), xyz))
    error, where = worst
    print("blender_check_bvh: Blender %s, fish %s, %d frames, %d joint positions: max error %.3e m "
          "(frame %d, joint %s: blender %s, joints.csv %s), tolerance %.1e m" %
          (bpy.app.version_string, fish, len(frames), compared, error, where[0], where[1],
           "(%.9f, %.9f, %.9f)" % where[2], "(%.9f, %.9f, %.9f)" % where[3], args.tol))
    return 0 if error <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
