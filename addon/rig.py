"""The rig from a bundle: mesh, armature, vertex groups, Armature modifier, action, camera.

Everything is named here and kept by reference, never looked up by a default name, so building
twice gives two rigs. Keys are written with keyframe_points.add + foreach_set (one call per
curve), not keyframe_insert per key. The world frame is space.py's.
"""
import json
import time
from dataclasses import dataclass

import bpy
import numpy as np

from . import footage as footage_mod
from . import space

LINEAR = 1  # BEZT_IPO_LIN, the value foreach_set takes for interpolation 'LINEAR'
PROP_RIG, PROP_ROLE, PROP_BUNDLE, PROP_BONES = "s3o_rig", "s3o_role", "s3o_bundle", "s3o_bones"


@dataclass
class Rig:
    name: str
    collection: object
    armature: object
    mesh: object
    camera: object
    action: object
    frame_start: int
    frame_count: int
    bone_names: list
    world_from_canonical: np.ndarray   # (4, 4)
    world_from_camera: np.ndarray      # (T, 4, 4), OpenCV camera axes
    seconds: dict


def unique_name(base):
    """base, or base + ' 2', ' 3', ... so that no collection or object of ours has it yet."""
    base = base[:40]
    taken = set(bpy.data.collections.keys()) | set(bpy.data.objects.keys()) | \
        set(bpy.data.actions.keys())
    name, i = base, 2
    while any(n == name or n.startswith(name + " ") for n in taken):
        name, i = f"{base} {i}", i + 1
    return name


def bone_names(bones):
    """Blender bone names (at most 63 bytes, unique) for the bundle's bones, in order."""
    out, seen = [], set()
    for i, b in enumerate(bones):
        n = b["name"].encode("utf-8")[:63].decode("utf-8", "ignore") or f"bone_{i}"
        while n in seen:
            n = f"{n[:56]}_{i}"
        seen.add(n)
        out.append(n)
    return out


def _curve(action, path, index, group, frames, values):
    fc = action.fcurves.new(path, index=index, action_group=group)
    kp = fc.keyframe_points
    kp.add(len(frames))
    co = np.empty((len(frames), 2), np.float32)
    co[:, 0], co[:, 1] = frames, values
    kp.foreach_set("co", co.ravel())
    kp.foreach_set("interpolation", [LINEAR] * len(frames))
    fc.update()
    return fc


def _ensure_object_mode(context):
    obj = context.view_layer.objects.active
    if obj is not None and obj.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")


def build(context, bundle, name=None, anchor="ROOT", clip=None, frame_start=1,
          set_scene=True):
    """A Rig for the bundle (bundle.Bundle) in a new collection of context.scene."""
    t0 = time.perf_counter()
    seconds = {}
    scene = context.scene
    _ensure_object_mode(context)
    name = unique_name("S3O " + (name or "Rig"))
    T = bundle.frame_count
    extent = bundle.extent
    names = bone_names(bundle.bones)
    parents = bundle.parents

    a = space.world_from_canonical(bundle.transforms, bundle.root, bundle.vertices)
    cam_w = space.world_from_camera(bundle.transforms, bundle.root, a, anchor)
    rest_v = bundle.vertices @ a[:3, :3].T + a[:3, 3]

    coll = bpy.data.collections.new(name)
    scene.collection.children.link(coll)

    # Mesh.
    me = bpy.data.meshes.new(name + " Mesh")
    me.from_pydata(rest_v.tolist(), [], bundle.faces.tolist())
    me.validate(clean_customdata=False)
    me.update()
    if len(me.polygons):
        me.polygons.foreach_set("use_smooth", [True] * len(me.polygons))
    mesh_ob = bpy.data.objects.new(name + " Mesh", me)
    coll.objects.link(mesh_ob)

    # Armature: edit bones need edit mode on the active object.
    arm = bpy.data.armatures.new(name + " Armature")
    arm.display_type = "OCTAHEDRAL"
    arm_ob = bpy.data.objects.new(name + " Rig", arm)
    arm_ob.show_in_front = True
    coll.objects.link(arm_ob)
    seconds["mesh"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    view_layer = context.view_layer
    prev_active = view_layer.objects.active
    view_layer.objects.active = arm_ob
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        ebs = []
        min_len = 1e-3 * extent
        for i, b in enumerate(bundle.bones):
            eb = arm.edit_bones.new(names[i])
            head = a[:3, :3] @ np.array(b["head"]) + a[:3, 3]
            tail = a[:3, :3] @ np.array(b["tail"]) + a[:3, 3]
            if np.linalg.norm(tail - head) < min_len:  # Blender drops zero-length bones
                tail = head + np.array([0.0, 0.0, max(0.05 * extent, min_len)])
            eb.head, eb.tail, eb.roll = head.tolist(), tail.tolist(), 0.0
            p = parents[i]
            if p >= 0:
                eb.parent = ebs[p]
                eb.use_connect = bool(np.linalg.norm(np.array(ebs[p].tail) - head) < 1e-5 * extent)
            ebs.append(eb)
        names = [eb.name for eb in ebs]
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    rest = np.array([np.array(arm.bones[n].matrix_local) for n in names])  # (B, 4, 4)
    seconds["armature"] = time.perf_counter() - t1

    # Skin: one vertex group per bone, an Armature modifier, and the mesh parented to the rig as
    # Blender's exporters expect (glTF's validator only warns NODE_SKINNED_MESH_NON_ROOT).
    t1 = time.perf_counter()
    w = bundle.weights
    for b_i, n in enumerate(names):
        vg = mesh_ob.vertex_groups.new(name=n)
        col = w[:, b_i]
        for v in np.nonzero(col > 0)[0].tolist():
            vg.add([v], float(col[v]), "REPLACE")
    mod = mesh_ob.modifiers.new(name="S3O Armature", type="ARMATURE")
    mod.object = arm_ob
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    mod.use_deform_preserve_volume = False
    mesh_ob.parent = arm_ob
    seconds["skin"] = time.perf_counter() - t1

    # Action: a key on every frame for every bone.
    t1 = time.perf_counter()
    poses = space.bone_world_poses(bundle.transforms, a, cam_w)
    basis = space.pose_basis(poses, rest, parents)
    loc, quat, scale = space.decompose(basis)
    quat = space.continuous_quaternions(quat)
    frames = np.arange(frame_start, frame_start + T, dtype=np.float64)
    action = bpy.data.actions.new(name + " Action")
    action.id_root = "OBJECT"
    arm_ob.animation_data_create().action = action
    keyed_scale = bool(np.abs(scale - 1.0).max() > 1e-6)
    for b_i, n in enumerate(names):
        pb = arm_ob.pose.bones[n]
        pb.rotation_mode = "QUATERNION"
        base = f'pose.bones["{bpy.utils.escape_identifier(n)}"]'
        for k in range(3):
            _curve(action, base + ".location", k, n, frames, loc[:, b_i, k])
        for k in range(4):
            _curve(action, base + ".rotation_quaternion", k, n, frames, quat[:, b_i, k])
        if keyed_scale:
            for k in range(3):
                _curve(action, base + ".scale", k, n, frames, scale[:, b_i, k])
    seconds["action"] = time.perf_counter() - t1

    # Camera: pose from world_from_camera, lens and shift from the intrinsics.
    t1 = time.perf_counter()
    W, H = bundle.image_size
    if W <= 0 or H <= 0:  # no size in the bundle: twice the principal point is the best guess
        W = int(round(2 * float(np.median(bundle.intrinsics[:, 0, 2]))))
        H = int(round(2 * float(np.median(bundle.intrinsics[:, 1, 2]))))
    cam = space.blender_camera(bundle.intrinsics, (W, H))
    cam_data = bpy.data.cameras.new(name + " Camera")
    cam_data.sensor_fit = cam["sensor_fit"]
    cam_data.sensor_width = cam["sensor_width"]
    cam_data.lens, cam_data.shift_x, cam_data.shift_y = (
        float(cam["lens"][0]), float(cam["shift_x"][0]), float(cam["shift_y"][0]))
    depth = np.asarray(bundle.posed_vertices()[..., 2])
    if depth.size:
        cam_data.clip_start = float(max(min(depth.min() * 0.1, 0.1), 1e-4))
        cam_data.clip_end = float(max(depth.max() * 10.0, 100.0))
    cam_ob = bpy.data.objects.new(name + " Camera", cam_data)
    cam_ob.rotation_mode = "QUATERNION"
    coll.objects.link(cam_ob)
    blender_cam = cam_w @ space.CV_TO_BLENDER_CAMERA
    c_loc, c_quat, _ = space.decompose(blender_cam)
    c_quat = space.continuous_quaternions(c_quat)
    cam_ob.location, cam_ob.rotation_quaternion = c_loc[0].tolist(), c_quat[0].tolist()
    cam_action = bpy.data.actions.new(name + " Camera Action")
    cam_action.id_root = "OBJECT"
    cam_ob.animation_data_create().action = cam_action
    for k in range(3):
        _curve(cam_action, "location", k, "Camera", frames, c_loc[:, k])
    for k in range(4):
        _curve(cam_action, "rotation_quaternion", k, "Camera", frames, c_quat[:, k])
    lens_action = bpy.data.actions.new(name + " Lens Action")
    lens_action.id_root = "CAMERA"
    cam_data.animation_data_create().action = lens_action
    for prop in ("lens", "shift_x", "shift_y"):
        _curve(lens_action, prop, 0, "Lens", frames, cam[prop])
    if clip is not None:
        clip.frame_start = frame_start
        footage_mod.show_behind(cam_data, clip)
    seconds["camera"] = time.perf_counter() - t1

    for ob, role in ((arm_ob, "armature"), (mesh_ob, "mesh"), (cam_ob, "camera")):
        ob[PROP_RIG], ob[PROP_ROLE], ob[PROP_BUNDLE] = name, role, bundle.path
    coll[PROP_RIG], coll[PROP_BUNDLE] = name, bundle.path
    arm[PROP_BONES] = json.dumps(names)
    # Row-major world_from_canonical, so scripts can carry canonical points into the world.
    arm_ob["s3o_world_from_canonical"] = [float(v) for v in a.ravel()]
    arm_ob["s3o_anchor"] = anchor

    if set_scene:
        scene.frame_start = frame_start
        scene.frame_end = frame_start + T - 1
        footage_mod.set_fps(scene, bundle.fps or (clip.fps if clip is not None else None))
        scene.render.resolution_x, scene.render.resolution_y = W, H
        scene.render.resolution_percentage = 100
        scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = cam["pixel_aspect"]
        scene.camera = cam_ob
        if clip is not None:
            scene.active_clip = clip
        scene.frame_set(frame_start)

    for ob in view_layer.objects:
        ob.select_set(False)
    arm_ob.select_set(True)
    view_layer.objects.active = arm_ob if arm_ob.name in view_layer.objects else prev_active
    seconds["total"] = time.perf_counter() - t0
    return Rig(name=name, collection=coll, armature=arm_ob, mesh=mesh_ob, camera=cam_ob,
               action=action, frame_start=frame_start, frame_count=T, bone_names=names,
               world_from_canonical=a, world_from_camera=cam_w, seconds=seconds)


def find(obj):
    """(armature, mesh, camera) of the rig obj belongs to, by our custom properties."""
    if obj is None or PROP_RIG not in obj:
        return None
    rig_name = obj[PROP_RIG]
    found = {}
    for ob in bpy.data.objects:
        if ob.get(PROP_RIG) == rig_name and ob.get(PROP_ROLE) in ("armature", "mesh", "camera"):
            found.setdefault(ob[PROP_ROLE], ob)
    if "armature" not in found:
        return None
    return found.get("armature"), found.get("mesh"), found.get("camera")
