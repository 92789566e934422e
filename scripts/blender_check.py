"""Imports one `interact2ar export --format bvh --format glb --format joints` folder into Blender
with the importers' default options and compares every bone's world position at every frame with
joints.npy, mapped to Blender's axes (Y up, +Z facing -> Z up: (x, y, z) -> (x, -z, y)).

Usage (Blender 3.4, Debian's `blender`; not part of the set-up or the tests):
  blender -b --python scripts/blender_check.py -- <export folder>
Prints one line per file and exits 1 when a bone is more than 1 mm off.
"""
import json
import os
import sys

import bpy
import numpy as np

TOLERANCE_M = 1e-3


def patch_bvh_importer():
    """Debian's Blender 3.4 runs on Python 3.11, which removed open()'s 'U' mode that its BVH
    importer still passes; this lets that one call open the file as plain text."""
    import io_anim_bvh.import_bvh as import_bvh

    builtin_open = open
    import_bvh.open = lambda file, mode="r", *args, **kwargs: builtin_open(file, mode.replace("U", ""), *args, **kwargs)


def to_blender(p):
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def bone_heads(armature, frame, subframe=0.0):
    bpy.context.scene.frame_set(frame, subframe=subframe)
    return {b.name: np.array(armature.matrix_world @ b.head) for b in armature.pose.bones}


def compare(armatures, joints, names, prefix, frame_of):
    """Worst distance over frames and joints between the bones called prefix+name and the joints."""
    worst = 0.0
    for t in range(joints.shape[0]):
        frame, subframe = frame_of(t)
        heads = {}
        for a in armatures:
            heads.update(bone_heads(a, frame, subframe))
        for j, name in enumerate(names):
            worst = max(worst, float(np.abs(heads[prefix + name] - joints[t, j]).max()))
    return worst


def main():
    folder = sys.argv[sys.argv.index("--") + 1]
    skeleton = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "framework", "data", "smplx_neutral_skeleton.json")
    names = json.load(open(skeleton))["joint_names"]  # joints.npy's joint order
    joints = to_blender(np.load(os.path.join(folder, "joints.npy")).astype(np.float64))  # [T, P, 55, 3]
    P = joints.shape[1]
    failed = False
    patch_bvh_importer()
    for p in range(P):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_anim.bvh(filepath=os.path.join(folder, "P%d.bvh" % (p + 1)))  # the defaults
        armature = bpy.context.object
        worst = compare([armature], joints[:, p], names, "", lambda t: (1 + t, 0.0))
        head = bone_heads(armature, 1)["head"]
        print("blender check: P%d.bvh: worst bone head %.2e m from joints.npy (frame 1 = first frame); head at z = %.3f m"
              % (p + 1, worst, head[2]))
        failed |= worst > TOLERANCE_M
    # Debian's numpy 1.24 no longer has np.bool, which Blender 3.4's glTF importer still uses.
    if not hasattr(np, "bool"):
        np.bool = bool
    # glTF: the scene's rate first, so that keys at t = k / 30 s land on whole frames.
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 30
    bpy.ops.import_scene.gltf(filepath=os.path.join(folder, "motion.glb"))  # the defaults
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    for p in range(P):
        prefix = "P%d_" % (p + 1)
        worst, first = min((compare(armatures, joints[:, p], names, prefix, lambda t, o=o: (o + t, 0.0)), o) for o in (0, 1))
        print("blender check: motion.glb %s: %d armature(s), worst bone head %.2e m from joints.npy (frame %d = first frame)"
              % (prefix[:-1], len(armatures), worst, first))
        failed |= worst > TOLERANCE_M
    print("blender check: %s" % ("FAILED" if failed else "every bone within 1 mm"))
    sys.exit(1 if failed else 0)


main()
