# Checks a `fishmocap export gltf` file in Blender: imports it headless, plays
# every fish's animation and compares the armature joint positions with
# joints.csv (docs/exports.md, gltf_animation.h).
#
#   blender -b --factory-startup --python-exit-code 1 \
#       --python blender_check_gltf.py -- ANIM.glb JOINTS_CSV [--fps 57] [--tol 1e-4] [--frames N]
#
# Frames and axes:
#   - The file's root node "tank" maps the tank frame (z up) to glTF's Y up:
#     (X, Y, Z)_gltf = (x, z, -y). Blender's importer converts glTF Y up to
#     its Z up: (X, Y, Z)_blender = (X, -Z, Y)_gltf. Together the Blender
#     world frame is the tank frame, (x, y, z) = (X, Y, Z)_blender.
#   - A joint's position is its pose bone's head in world coordinates,
#     armature.matrix_world @ pose_bone.head.
#   - glTF keys sit at frame / fps seconds. The importer places time t at
#     Blender frame t * scene.render.fps (an integer), so the script sets
#     scene.render.fps = round(fps) before the import and samples fishmocap
#     frame f at Blender frame f * round(fps) / fps (with a subframe).
#   - Each fish's animation "fish_<id>" lands on its armature as a muted NLA
#     track of that name; the script makes that track's action the active one.
#   - The importer needs numpy, which Debian's blender package does not pull
#     in (python3-numpy); without it the check exits 77.
# Exits 0 when every compared joint is within --tol metres, 1 when not or on
# a malformed input, and 77 when bpy or the glTF importer is unavailable.
import argparse
import csv
import math
import sys

SKIP = 77


def parse_args():
    # Inside blender the script's arguments follow "--"; under plain python, sys.argv[1:].
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    parser = argparse.ArgumentParser(prog="blender_check_gltf.py")
    parser.add_argument("gltf")
    parser.add_argument("joints_csv")
    parser.add_argument("--fps", type=float, default=57.0)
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


def sample(frames, count):
    if count <= 0 or count >= len(frames):
        return frames
    return sorted({frames[round(i * (len(frames) - 1) / (count - 1))] for i in range(count)}) if count > 1 else frames[:1]


def main():
    args = parse_args()
    if not (args.fps > 0 and math.isfinite(args.fps)):
        raise SystemExit("--fps must be finite and > 0")
    try:
        import bpy
    except ImportError:
        print("blender_check_gltf: bpy is not available (run inside blender)")
        return SKIP
    try:
        bpy.ops.import_scene.gltf.get_rna_type()
    except (AttributeError, KeyError):
        print("blender_check_gltf: Blender has no glTF importer (io_scene_gltf2)")
        return SKIP
    try:
        import numpy  # noqa: F401  (the glTF importer needs it; Debian: python3-numpy)
    except ImportError:
        print("blender_check_gltf: Blender's Python has no numpy, which its glTF importer needs "
              "(Debian: apt-get install python3-numpy)")
        return SKIP

    expected = read_joints(args.joints_csv)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = max(1, round(args.fps))
    scene.render.fps_base = 1.0
    # import_shading SMOOTH: the default NORMALS path of Blender 3.4's importer
    # uses np.bool, which numpy 1.24 (Debian bookworm) no longer has. Shading
    # does not touch the armature.
    result = bpy.ops.import_scene.gltf(filepath=args.gltf, import_shading="SMOOTH")
    if "FINISHED" not in result:
        raise SystemExit("import of %s failed: %s" % (args.gltf, result))

    # Fish id -> armature object, from the NLA track "fish_<id>" each armature carries.
    armatures = {}
    for obj in scene.objects:
        if obj.type != "ARMATURE" or not obj.animation_data:
            continue
        for track in obj.animation_data.nla_tracks:
            if track.name.startswith("fish_") and track.strips:
                fish = track.name[len("fish_"):]
                if fish in armatures:
                    raise SystemExit("two armatures carry animation %s" % track.name)
                armatures[fish] = obj
                obj.animation_data.action = track.strips[0].action
    fishes = sorted({fish for fish, _ in expected})
    missing = [fish for fish in fishes if fish not in armatures]
    if missing:
        raise SystemExit("no armature with animation fish_<id> for fish %s (armatures: %s)" %
                         (", ".join(missing), ", ".join(sorted(armatures)) or "none"))

    scale = scene.render.fps / args.fps
    worst = (0.0, None)
    compared = 0
    num_frames = 0
    for fish in fishes:
        arm = armatures[fish]
        bones = arm.pose.bones
        frames = sample(sorted(frame for f, frame in expected if f == fish), args.frames)
        num_frames += len(frames)
        for frame in frames:
            blender_frame = frame * scale
            whole = math.floor(blender_frame)
            scene.frame_set(whole, subframe=blender_frame - whole)
            for joint, xyz in expected[(fish, frame)].items():
                bone = bones.get(joint)
                if bone is None:
                    raise SystemExit("fish %s: armature %s has no bone %s" % (fish, arm.name, joint))
                head = arm.matrix_world @ bone.head
                error = math.dist(head, xyz)
                compared += 1
                if error > worst[0] or worst[1] is None:
                    worst = (error, (fish, frame, joint, tuple(head), xyz))
    error, where = worst
    print("blender_check_gltf: Blender %s, %d fish, %d frames, %d joint positions: max error %.3e m "
          "(fish %s, frame %d, joint %s: blender %s, joints.csv %s), tolerance %.1e m" %
          (bpy.app.version_string, len(fishes), num_frames, compared, error, where[0], where[1], where[2],
           "(%.9f, %.9f, %.9f)" % where[3], "(%.9f, %.9f, %.9f)" % where[4], args.tol))
    return 0 if error <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
