"""Figures for the rig building step (not a test: it asserts nothing, it measures).

blender -b --factory-startup --python blender_tests/bench_rig.py [-- FRAMES CHAIN LEGS]

Builds a rig of FRAMES frames (default 100) with CHAIN + LEGS bones (default 10 + 10) and about
3,900 vertices, prints the time of each part, then writes the same keys again with
keyframe_insert (one call per bone, channel and frame) for comparison, and times the exports.
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
T, CHAIN, LEGS = (int(a) for a in (argv + ["100", "10", "10"][len(argv):])[:3])

s3o = common.install_addon(native="none")
tmp = common.tmpdir("s3o-bench-")
t0 = time.perf_counter()
arrays = common.bundle_arrays(frames=T, chain=CHAIN, legs=LEGS, rings=12, sides=16)
path = common.write_bundle(os.path.join(tmp, "b"), arrays)
t_make = time.perf_counter() - t0
B, N = len(arrays["meta"]["bones"]), len(arrays["canonical_vertices"])

t0 = time.perf_counter()
b = s3o.bundle.read_bundle(path)
t_read = time.perf_counter() - t0
r = s3o.rig.build(bpy.context, b, name="bench")
print(f"bundle: {T} frames, {B} bones, {N} vertices, {len(arrays['faces'])} faces "
      f"(made in {t_make:.2f} s, read in {t_read:.3f} s)")
print("rig.build: " + ", ".join(f"{k} {v:.3f} s" for k, v in r.seconds.items()))

# The same keys with keyframe_insert, as most add-ons write them.
arm = r.armature
src = arm.animation_data.action
values = {}
for fc in src.fcurves:
    co = np.empty(len(fc.keyframe_points) * 2)
    fc.keyframe_points.foreach_get("co", co)
    values[(fc.data_path, fc.array_index)] = co[1::2]
slow = bpy.data.actions.new("bench keyframe_insert")
arm.animation_data.action = slow
t0 = time.perf_counter()
for t in range(T):
    f = 1 + t
    for n in r.bone_names:
        pb = arm.pose.bones[n]
        base = f'pose.bones["{n}"]'
        pb.location = [values[(base + ".location", k)][t] for k in range(3)]
        pb.rotation_quaternion = [values[(base + ".rotation_quaternion", k)][t] for k in range(4)]
        pb.keyframe_insert("location", frame=f, group=n)
        pb.keyframe_insert("rotation_quaternion", frame=f, group=n)
t_insert = time.perf_counter() - t0
keys = sum(len(fc.keyframe_points) for fc in slow.fcurves)
print(f"keyframe_insert: {t_insert:.3f} s for the same {keys} keys; foreach_set (action part of "
      f"rig.build): {r.seconds['action']:.3f} s, {t_insert / max(r.seconds['action'], 1e-9):.0f}x "
      f"faster")
arm.animation_data.action = src

for ext, fn in (("glb", s3o.export.export_glb), ("fbx", s3o.export.export_fbx)):
    t0 = time.perf_counter()
    out = fn(bpy.context, r.armature, r.mesh, r.camera, os.path.join(tmp, "bench." + ext))
    print(f"export {ext}: {time.perf_counter() - t0:.2f} s, {os.path.getsize(out) / 1e6:.1f} MB")
common.forget_addon()
common.rmtree(tmp)
sys.stdout.flush()
os._exit(0)
