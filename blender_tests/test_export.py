"""Export of a rig to glTF binary and FBX.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_export.py

- the .glb passes the Khronos glTF validator (npm gltf-validator, run with node) with no errors:
  one skin, at most 4 influences, one animation, the camera;
- imported back into Blender it has the same bones and frames, and its mesh deforms like ours;
- the .fbx imports back with the same bones (no leaf bones) and a key on every frame.
"""
import json
import os
import shutil
import struct
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

VALIDATOR = os.path.join(common.HERE, "validate_gltf.js")


def glb_json(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, _, _ = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67, "not a glb"
    length, kind = struct.unpack_from("<II", data, 12)
    return json.loads(data[20:20 + length].decode("utf-8"))


def world_verts(ob):
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    mw = np.array(ev.matrix_world)
    return co.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3]


def clear_scene():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob)
    for coll in (bpy.data.actions, bpy.data.armatures, bpy.data.meshes, bpy.data.cameras):
        for item in list(coll):
            coll.remove(item)


def body(c):
    common.install_addon(native="none")
    tmp = common.tmpdir("s3o-export-")
    T = 12
    arrays = common.bundle_arrays(frames=T, chain=3, legs=2)
    B = len(arrays["meta"]["bones"])
    extent = float(np.ptp(arrays["canonical_vertices"], axis=0).max())
    path = common.write_bundle(os.path.join(tmp, "creature"), arrays)
    c.check(bpy.ops.s3o.build_rig(bundle=path) == {"FINISHED"}, "rig built")
    scene = bpy.context.scene
    arm = bpy.context.active_object
    c.check(arm is not None and arm.get("s3o_role") == "armature", "the new rig is active")
    mesh = next(ob for ob in bpy.data.objects if ob.get("s3o_rig") == arm["s3o_rig"]
                and ob.get("s3o_role") == "mesh")
    ours = {}
    for f in (1, 6, 12):
        scene.frame_set(f)
        ours[f] = world_verts(mesh)

    # glTF binary.
    glb = os.path.join(tmp, "rig.glb")
    c.check(bpy.ops.s3o.export_glb(filepath=glb) == {"FINISHED"} and os.path.getsize(glb) > 0,
            "the .glb is written")
    c.check(not [f for f in os.listdir(tmp) if "partial" in f], "no partial file left")
    doc = glb_json(glb)
    c.check(len(doc.get("skins", [])) == 1 and len(doc["skins"][0]["joints"]) == B,
            f"one skin with {B} joints")
    c.check(len(doc.get("animations", [])) == 1, f"one animation, not {len(doc.get('animations', []))}")
    c.check(len(doc.get("cameras", [])) == 1, "the camera is in the .glb")
    anim = doc["animations"][0]
    counts = {doc["accessors"][s["input"]]["count"] for s in anim["samplers"]}
    c.check(counts == {T}, f"every animation channel has {T} samples: {counts}")
    cam_nodes = [i for i, n in enumerate(doc["nodes"]) if "camera" in n]
    animated = {ch["target"]["node"] for ch in anim["channels"]}
    c.check(cam_nodes and (cam_nodes[0] in animated or
                           any(doc["nodes"][p].get("children", []) and cam_nodes[0] in
                               doc["nodes"][p]["children"] and p in animated
                               for p in range(len(doc["nodes"])))),
            "the camera's motion is in the animation")
    if shutil.which("node") and os.path.isdir(os.path.join(common.REPO, "tools", "gltf-validator",
                                                           "node_modules", "gltf-validator")):
        r = subprocess.run(["node", VALIDATOR, glb], capture_output=True, text=True, timeout=60)
        report = json.loads(r.stdout.strip().splitlines()[-1]) if r.stdout.strip() else {}
        c.check(r.returncode == 0 and report.get("numErrors") == 0,
                f"the Khronos validator finds no errors: rc {r.returncode} {r.stdout[-2000:]} {r.stderr}")
        info = report.get("info", {})
        c.check(info.get("animationCount") == 1 and info.get("hasSkins") is True and
                info.get("maxInfluences", 99) <= 4,
                f"validator info: animations {info.get('animationCount')}, skins "
                f"{info.get('hasSkins')}, influences {info.get('maxInfluences')}")
        print(f"gltf-validator warnings: {report.get('warnings')}")
        print(f"gltf-validator: {report.get('numErrors')} errors, {report.get('numWarnings')} "
              f"warnings, {report.get('numInfos')} infos")
    else:
        c.check(False, "the glTF validator is not installed: run scripts/setup "
                       "(scripts/setup.d/50-gltf-validator.sh)")

    # FBX, written before the scene is cleared.
    fbx = os.path.join(tmp, "rig.fbx")
    bpy.context.view_layer.objects.active = arm
    c.check(bpy.ops.s3o.export_fbx(filepath=fbx) == {"FINISHED"} and os.path.getsize(fbx) > 0,
            "the .fbx is written")

    # Back into Blender: same bones, same frames, same deformation. Debian's Blender 3.4 glTF
    # importer still uses np.bool, which numpy 1.24 removed; give it the old alias back.
    if "bool" not in np.__dict__:
        np.bool = bool
    clear_scene()
    bpy.ops.import_scene.gltf(filepath=glb)
    arms = [ob for ob in bpy.data.objects if ob.type == "ARMATURE"]
    c.check(len(arms) == 1 and len(arms[0].data.bones) == B,
            f"the .glb imports with {B} bones: {[len(a.data.bones) for a in arms]}")
    frames = set()
    for act in bpy.data.actions:
        for fc in act.fcurves:
            co = np.empty(len(fc.keyframe_points) * 2)
            fc.keyframe_points.foreach_get("co", co)
            frames |= set(np.round(co[0::2], 3).tolist())
    c.check(len(frames) == T, f"the .glb imports with {T} frames: {len(frames)}")
    meshes = [ob for ob in bpy.data.objects if ob.type == "MESH"]
    first = min(frames) if frames else 1
    if meshes:
        worst = 0.0
        for f in (1, 6, 12):
            scene.frame_set(int(round(first + f - 1)))
            got = world_verts(meshes[0])
            if got.shape == ours[f].shape:
                worst = max(worst, float(np.abs(got - ours[f]).max()) / extent)
            else:
                worst = np.inf
        c.check(worst < 1e-3, f"the imported .glb deforms like the rig ({worst:.2e} of extent)")
        print(f"glb round trip: worst vertex difference {worst:.2e} of the extent")

    clear_scene()
    bpy.ops.import_scene.fbx(filepath=fbx)
    arms = [ob for ob in bpy.data.objects if ob.type == "ARMATURE"]
    c.check(len(arms) == 1 and len(arms[0].data.bones) == B,
            f"the .fbx imports with {B} bones (no leaf bones): {[len(a.data.bones) for a in arms]}")
    if arms and arms[0].animation_data and arms[0].animation_data.action:
        lens = {len(fc.keyframe_points) for fc in arms[0].animation_data.action.fcurves}
        c.check(lens == {T}, f"every FBX curve keeps a key on each of the {T} frames: {lens}")
    else:
        c.check(False, "the .fbx imports with an action")
    common.rmtree(tmp)


common.run_test("test_export", body)
