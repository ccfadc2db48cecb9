"""The rig built from a bundle made here reproduces the bundle in Blender.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_rig.py

- the armature has the bundle's bones, hierarchy, rest heads/tails, connected where they meet;
- for every frame the mesh Blender evaluates (depsgraph, Armature modifier), seen through the
  Blender camera, equals the bundle's posed vertices to 1e-4 of the body's extent;
- the camera projects every vertex to the pixel the bundle's intrinsics give;
- the action has a key on every frame for every bone; the root stays at rest (anchor ROOT);
- building twice gives two working rigs; anchor CAMERA and non-square pixels work;
- the footage becomes the camera's background and sets the scene's range.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

CV_TO_BL = np.diag([1.0, -1.0, -1.0, 1.0])


def rig_objects(name):
    """Our rig's objects by the custom properties the add-on sets (never by default names)."""
    found = {}
    for ob in bpy.data.objects:
        if ob.get("s3o_rig") == name:
            found[ob["s3o_role"]] = ob
    return found["armature"], found["mesh"], found["camera"]


def evaluated(ob, depsgraph):
    ev = ob.evaluated_get(depsgraph)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    mw = np.array(ev.matrix_world)
    co = co.reshape(-1, 3)
    return co @ mw[:3, :3].T + mw[:3, 3]


def blender_pixels(scene, cam_ob, depsgraph, pts):
    """Pixels (x right, y down, origin top-left) of world points by Blender's own projection."""
    r = scene.render
    ev = cam_ob.evaluated_get(depsgraph)
    proj = np.array(ev.calc_matrix_camera(depsgraph, x=r.resolution_x, y=r.resolution_y,
                                          scale_x=r.pixel_aspect_x, scale_y=r.pixel_aspect_y))
    view = np.linalg.inv(np.array(ev.matrix_world))
    h = np.concatenate([pts, np.ones((len(pts), 1))], 1) @ (proj @ view).T
    ndc = h[:, :2] / h[:, 3:4]
    return np.stack([(ndc[:, 0] + 1) / 2 * r.resolution_x,
                     (1 - (ndc[:, 1] + 1) / 2) * r.resolution_y], 1)


def check_rig(c, s3o, arrays, name, label, anchor="ROOT", frames=None):
    meta = arrays["meta"]
    X, G = arrays["canonical_vertices"], arrays["bone_transforms"]
    P, K = arrays["posed_vertices"], arrays["intrinsics"]
    T, B = G.shape[:2]
    extent = float(np.ptp(X, axis=0).max())
    arm_ob, mesh_ob, cam_ob = rig_objects(name)
    scene = bpy.context.scene
    names = json.loads(arm_ob.data["s3o_bones"])
    A = np.array(arm_ob["s3o_world_from_canonical"]).reshape(4, 4)
    c.check(np.allclose(A[:3, :3] @ A[:3, :3].T, np.eye(3), atol=1e-9),
            f"{label}: world_from_canonical is a rotation")

    # Bones and hierarchy.
    bones = arm_ob.data.bones
    c.check(len(bones) == B, f"{label}: {len(bones)} bones, bundle has {B}")
    for i, b in enumerate(meta["bones"]):
        bone = bones.get(names[i])
        if not c.check(bone is not None, f"{label}: bone {b['name']} missing"):
            continue
        c.check(bone.name == b["name"], f"{label}: bone {i} named {bone.name}, not {b['name']}")
        want_parent = names[b["parent"]] if b["parent"] >= 0 else None
        got_parent = bone.parent.name if bone.parent else None
        c.check(got_parent == want_parent, f"{label}: {bone.name} parent {got_parent}, "
                                           f"want {want_parent}")
        head = A[:3, :3] @ np.array(b["head"]) + A[:3, 3]
        tail = A[:3, :3] @ np.array(b["tail"]) + A[:3, 3]
        c.check(np.abs(np.array(bone.head_local) - head).max() < 1e-5 * extent,
                f"{label}: {bone.name} head at the bundle's head")
        c.check(np.abs(np.array(bone.tail_local) - tail).max() < 1e-5 * extent,
                f"{label}: {bone.name} tail at the bundle's tail")
        if b["parent"] >= 0:
            meets = np.allclose(b["head"], meta["bones"][b["parent"]]["tail"], atol=1e-6)
            c.check(bone.use_connect == meets, f"{label}: {bone.name} connected={bone.use_connect}, "
                                               f"head meets parent tail={meets}")
    for i, b in enumerate(meta["bones"]):
        if b["name"].startswith("leg"):  # legs hang down (+y in the bundle's camera-like space)
            bone = bones.get(names[i])
            c.check(bone.tail_local[2] < bone.head_local[2] - 0.5 * bone.length,
                    f"{label}: {bone.name} hangs down in the world (z up)")
    mod = [m for m in mesh_ob.modifiers if m.type == "ARMATURE"]
    c.check(len(mod) == 1 and mod[0].object == arm_ob, f"{label}: one Armature modifier on the rig")

    # Vertex groups carry the weights.
    W = arrays["skin_weights"]
    vg_index = {vg.index: vg.name for vg in mesh_ob.vertex_groups}
    Wb = np.zeros_like(W, dtype=np.float64)
    col = {n: i for i, n in enumerate(names)}
    for v in mesh_ob.data.vertices:
        for g in v.groups:
            Wb[v.index, col[vg_index[g.group]]] = g.weight
    c.check(np.abs(Wb - W).max() < 1e-6, f"{label}: vertex groups hold the skin weights")

    # Keys on every frame for every bone.
    act = arm_ob.animation_data.action
    want = np.arange(1, T + 1, dtype=np.float64)
    for n in names:
        for prop, count in (("location", 3), ("rotation_quaternion", 4)):
            path = f'pose.bones["{n}"].{prop}'
            for k in range(count):
                fc = act.fcurves.find(path, index=k)
                if not c.check(fc is not None, f"{label}: no curve {path}[{k}]"):
                    continue
                co = np.empty(len(fc.keyframe_points) * 2)
                fc.keyframe_points.foreach_get("co", co)
                c.check(len(fc.keyframe_points) == T and np.allclose(co[0::2], want),
                        f"{label}: {path}[{k}] has keys on frames 1..{T}")
    c.check(scene.frame_start == 1 and scene.frame_end == T,
            f"{label}: scene frames {scene.frame_start}..{scene.frame_end}, want 1..{T}")
    c.check(abs(scene.render.fps / scene.render.fps_base - meta["fps"]) < 1e-6,
            f"{label}: scene fps {scene.render.fps / scene.render.fps_base}, want {meta['fps']}")
    c.check((scene.render.resolution_x, scene.render.resolution_y) == tuple(meta["image_size"]),
            f"{label}: render resolution is the footage's")

    # Every frame: evaluated mesh vs posed vertices; projection vs intrinsics.
    worst_mesh = worst_px = worst_px2 = worst_root = 0.0
    cam_locs = []
    root_name = names[[i for i, b in enumerate(meta["bones"]) if b["parent"] == -1][0]]
    for t in (frames if frames is not None else range(T)):
        scene.frame_set(1 + t)
        dg = bpy.context.evaluated_depsgraph_get()
        got = evaluated(mesh_ob, dg)
        cam_mw = np.array(cam_ob.evaluated_get(dg).matrix_world)
        cam_locs.append(cam_mw[:3, 3].copy())
        cv_to_world = cam_mw @ CV_TO_BL
        want_w = P[t].astype(np.float64) @ cv_to_world[:3, :3].T + cv_to_world[:3, 3]
        worst_mesh = max(worst_mesh, float(np.abs(got - want_w).max()) / extent)
        px = blender_pixels(scene, cam_ob, dg, got)
        x = P[t].astype(np.float64)
        kp = (x @ K[t].astype(np.float64).T)
        kp = kp[:, :2] / kp[:, 2:3]
        worst_px = max(worst_px, float(np.abs(px - kp).max()))
        ev_cam = cam_ob.evaluated_get(dg)
        r = scene.render
        for i in range(0, len(got), max(1, len(got) // 7)):
            ndc = world_to_camera_view(scene, ev_cam, Vector(got[i]))
            uv = np.array([ndc.x * r.resolution_x, (1 - ndc.y) * r.resolution_y])
            worst_px2 = max(worst_px2, float(np.abs(uv - kp[i]).max()))
        if anchor == "ROOT":
            pb = arm_ob.pose.bones[root_name]
            worst_root = max(worst_root, float(np.abs(np.array(pb.matrix) -
                                                      np.array(pb.bone.matrix_local)).max()))
    print(f"{label}: worst mesh error {worst_mesh:.2e} of extent, projection "
          f"{worst_px:.2e} px (calc_matrix_camera), {worst_px2:.2e} px (world_to_camera_view)")
    c.check(worst_mesh < 1e-4, f"{label}: evaluated mesh off the posed vertices by {worst_mesh:.2e} "
                               f"of the extent (allowed 1e-4)")
    c.check(worst_px < 1e-2, f"{label}: Blender's projection off the intrinsics by {worst_px:.3g} px")
    c.check(worst_px2 < 1e-2, f"{label}: world_to_camera_view off the intrinsics by {worst_px2:.3g} px")
    if anchor == "ROOT":
        c.check(worst_root < 1e-5, f"{label}: root bone stays at rest (off by {worst_root:.2e})")
    else:
        spread = float(np.ptp(np.array(cam_locs), axis=0).max())
        c.check(spread < 1e-6, f"{label}: camera stays put with anchor CAMERA (moves {spread:.2e})")


def body(c):
    s3o = common.install_addon(native="none")
    tmp = common.tmpdir("s3o-rig-")
    arrays = common.bundle_arrays(frames=24, chain=3, legs=2)
    path = common.write_bundle(os.path.join(tmp, "creature"), arrays)
    ok, out = common.check_bundle_tool(path)
    if ok is not None:
        c.check(ok, f"the test's own bundle passes check_bundle.py --strict-kinematic: {out}")

    # A camera and a clip of the footage, so the rig shows it behind.
    fdir, mdir = common.make_clip(os.path.join(tmp, "clip"), frames=24, size=(320, 240))
    scene = bpy.context.scene
    scene.s3o.footage = fdir
    scene.s3o.masks = mdir
    c.check(bpy.ops.s3o.import_footage() == {"FINISHED"}, "Import Footage finishes")
    clip = scene.s3o.clip
    c.check(clip is not None and clip.frame_duration == 24, "the clip has the 24 frames")
    c.check(scene.frame_end == 24 and scene.frame_start == 1, "import set the scene range")

    c.check(bpy.ops.s3o.build_rig(bundle=path) == {"FINISHED"}, "Build Rig finishes")
    first = s3o.operators.STATE.last_rig
    check_rig(c, s3o, arrays, first, "rig 1")
    _, _, cam_ob = rig_objects(first)
    bgs = list(cam_ob.data.background_images)
    c.check(len(bgs) == 1 and bgs[0].source == "MOVIE_CLIP" and bgs[0].clip == clip and
            cam_ob.data.show_background_images, "the footage is the camera's background")
    c.check(scene.camera == cam_ob, "the rig's camera is the scene camera")

    # Twice: two rigs, both right, names distinct.
    c.check(bpy.ops.s3o.build_rig(bundle=path) == {"FINISHED"}, "Build Rig finishes twice")
    second = s3o.operators.STATE.last_rig
    c.check(second != first, f"second rig has its own name ({first!r} vs {second!r})")
    a1, m1, c1 = rig_objects(first)
    a2, m2, c2 = rig_objects(second)
    c.check(len({a1, a2, m1, m2, c1, c2}) == 6, "two rigs have six distinct objects")
    c.check(a1.animation_data.action != a2.animation_data.action, "each rig has its own action")
    check_rig(c, s3o, arrays, second, "rig 2", frames=[0, 11, 23])
    check_rig(c, s3o, arrays, first, "rig 1 after rig 2", frames=[5])

    # Anchor CAMERA, and non-square pixels (fx / fy = 1.1).
    c.check(bpy.ops.s3o.build_rig(bundle=path, anchor="CAMERA") == {"FINISHED"}, "anchor CAMERA")
    check_rig(c, s3o, arrays, s3o.operators.STATE.last_rig, "anchor CAMERA", anchor="CAMERA",
              frames=[0, 7, 23])
    arrays2 = common.bundle_arrays(frames=6, chain=2, legs=1, aspect=1.1, image_size=(300, 200))
    path2 = common.write_bundle(os.path.join(tmp, "aspect"), arrays2)
    scene.s3o.clip = None
    scene.s3o.footage = ""
    c.check(bpy.ops.s3o.build_rig(bundle=path2) == {"FINISHED"}, "Build Rig on non-square pixels")
    check_rig(c, s3o, arrays2, s3o.operators.STATE.last_rig, "aspect 1.1")
    c.check(abs(scene.render.pixel_aspect_y / scene.render.pixel_aspect_x - 1.1) < 1e-5,
            "pixel aspect y/x = fx/fy")

    # Footage from a video file: its frames and frame rate.
    vid, _ = common.make_clip(os.path.join(tmp, "video"), frames=24, size=(320, 240), video=True)
    scene.s3o.footage = vid
    c.check(bpy.ops.s3o.import_footage() == {"FINISHED"}, "Import Footage of a video")
    clip = scene.s3o.clip
    c.check(clip is not None and clip.source == "MOVIE" and clip.frame_duration == 24,
            f"the video's 24 frames: {clip and (clip.source, clip.frame_duration)}")
    c.check(abs(scene.render.fps / scene.render.fps_base - 25.0) < 1e-3,
            f"the scene takes the video's 25 fps: {scene.render.fps / scene.render.fps_base}")

    # A broken bundle is a clear error, not a crash or a half rig.
    n_obj = len(bpy.data.objects)
    os.remove(os.path.join(path2, "faces.npy"))
    try:
        bpy.ops.s3o.build_rig(bundle=path2)
        c.check(False, "a bundle without faces.npy is refused")
    except RuntimeError as e:
        c.check("faces.npy" in str(e), f"the error names the missing file: {e}")
    c.check(len(bpy.data.objects) == n_obj, "a refused bundle adds no objects")
    common.rmtree(tmp)


common.run_test("test_rig", body)
