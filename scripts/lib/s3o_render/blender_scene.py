"""The Blender side of the renderer: objects, materials, the creature's rig and walk, the camera.

Every object is created and named here and held by reference; nothing is looked up by
Blender's default names. Meshes are built from numpy arrays with foreach_set, so the vertex and
face order of the ground truth is the order Blender renders.
"""
import math

import bmesh
import bpy
import numpy as np
from mathutils import Matrix

from . import camera as cam
from . import creature as cr
from . import textures as tx

SKY = (0.62, 0.72, 0.85)


def empty_scene(W, H, fps, engine, alpha, background):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.name = "s3o_groundtruth"
    r = scene.render
    r.engine = engine
    r.resolution_x, r.resolution_y, r.resolution_percentage = W, H, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.fps = max(1, int(round(fps)))
    r.fps_base = r.fps / fps
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGBA" if alpha else "RGB"
    r.image_settings.color_depth = "8"
    r.image_settings.compression = 15
    r.film_transparent = bool(alpha)
    r.use_file_extension = True
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    world = bpy.data.worlds.new("s3o_world")
    scene.world = world
    world.color = SKY
    world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Color"].default_value = (*SKY, 1.0)
    bg.inputs["Strength"].default_value = 1.0
    out = nt.nodes.new("ShaderNodeOutputWorld")
    nt.links.new(bg.outputs["Background"], out.inputs["Surface"])
    if engine == "BLENDER_WORKBENCH":
        sh = scene.display.shading
        sh.light = "STUDIO"
        sh.color_type = "TEXTURE"
        sh.use_world_space_lighting = True     # light fixed in the world, not following the camera
        sh.show_cavity = False
        sh.show_shadows = False
        sh.show_specular_highlight = False     # highlights slide over the skin; flow dislikes that
        scene.display.render_aa = "5"          # 5 samples: smooth edges at half the cost of 8
    else:
        scene.eevee.taa_render_samples = 8
        sun_data = bpy.data.lights.new("s3o_sun_light", "SUN")
        sun_data.energy = 3.0
        sun = bpy.data.objects.new("s3o_sun", sun_data)
        sun.rotation_euler = (math.radians(40), math.radians(10), math.radians(30))
        scene.collection.objects.link(sun)
    return scene


def textured_material(name, rgb):
    h, w, _ = rgb.shape
    img = bpy.data.images.new(f"{name}_image", w, h, alpha=False)
    img.pixels.foreach_set(tx.to_blender_pixels(rgb))
    img.pack()
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    tex.interpolation = "Linear"
    bsdf.inputs["Roughness"].default_value = 0.85
    bsdf.inputs["Specular"].default_value = 0.1
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    nt.nodes.active = tex                   # Workbench's texture mode shows the active image node
    return mat


def mesh_object(scene, name, V, F, uv=None, material=None, smooth=True):
    """A mesh object from V (N, 3) and triangles F (M, 3), in that order; per-corner uv (M, 3, 2)."""
    V = np.asarray(V, np.float32)
    F = np.asarray(F, np.int32)
    me = bpy.data.meshes.new(f"{name}_mesh")
    me.vertices.add(len(V))
    me.vertices.foreach_set("co", V.ravel())
    me.loops.add(3 * len(F))
    me.loops.foreach_set("vertex_index", F.ravel())
    me.polygons.add(len(F))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(F), 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(F), 3, np.int32))
    me.polygons.foreach_set("use_smooth", np.full(len(F), smooth, bool))
    me.update(calc_edges=True)
    if uv is not None:
        layer = me.uv_layers.new(name="s3o_uv")
        layer.data.foreach_set("uv", np.asarray(uv, np.float32).ravel())
    if material is not None:
        me.materials.append(material)
    if len(me.vertices) != len(V) or len(me.polygons) != len(F):
        raise RuntimeError(f"Blender changed the mesh {name}: {len(me.vertices)} vertices, {len(me.polygons)} faces")
    ob = bpy.data.objects.new(name, me)
    scene.collection.objects.link(ob)
    return ob


def add_ground(scene, centre, size, seed, tile=1.5):
    h = size / 2
    V = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], float) + [centre[0], centre[1], 0]
    F = np.array([[0, 1, 2], [0, 2, 3]])
    uv = V[F][:, :, :2] / tile
    return mesh_object(scene, "s3o_ground", V, F, uv, textured_material("s3o_ground_material", tx.ground(seed)), False)


def add_camera(scene):
    data = bpy.data.cameras.new("s3o_camera_data")
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = cam.SENSOR_WIDTH_MM
    data.shift_x = data.shift_y = 0.0
    data.clip_start, data.clip_end = 0.02, 500.0
    ob = bpy.data.objects.new("s3o_camera", data)
    scene.collection.objects.link(ob)
    scene.camera = ob
    return ob


def set_camera(ob, c2w, f_px, W):
    ob.matrix_world = Matrix(c2w.tolist())
    ob.data.lens = cam.lens_mm(f_px, W)


# ---------------------------------------------------------------------------------------------
# the creature

def creature_mesh(p, bones):
    """Vertices (N, 3) and triangles (M, 3) of the metaball union of the creature's blobs."""
    scene = bpy.context.scene
    mb = bpy.data.metaballs.new("s3o_blobs_data")
    size = max(b.tail[0] for b in bones) - min(b.tail[0] for b in bones)
    mb.resolution = mb.render_resolution = 0.011 * max(size, 0.5)
    mb.threshold = 0.6
    for kind, c, r, half in cr.blobs(p, bones):
        e = mb.elements.new(type=kind)
        e.co = tuple(c)
        e.radius = r
        e.stiffness = 2.0
        if half is not None:
            e.size_x, e.size_y, e.size_z = (float(v) for v in half)
    ob = bpy.data.objects.new("s3o_blobs", mb)
    scene.collection.objects.link(ob)
    dg = bpy.context.evaluated_depsgraph_get()
    me = bpy.data.meshes.new_from_object(ob.evaluated_get(dg))
    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.triangulate(bm, faces=bm.faces[:])
    bm.verts.index_update()
    V = np.array([v.co[:] for v in bm.verts], float)
    F = np.array([[v.index for v in f.verts] for f in bm.faces], np.int64)
    bm.free()
    bpy.data.objects.remove(ob)
    bpy.data.metaballs.remove(mb)
    bpy.data.meshes.remove(me)
    # drop vertices no triangle uses (the ground truth holds only the surface)
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    remap = np.cumsum(used) - 1
    return V[used], remap[F]


def build_creature(scene, p, bones, seed):
    """The creature's mesh object, parented to its armature (vertex groups = bones). Returns
    (mesh object, rig object, rest vertices (N, 3), faces (M, 3), weights (N, B))."""
    V, F = creature_mesh(p, bones)
    # stand on the ground: shift mesh and bones so the lowest point is at z = 0
    dz = float(V[:, 2].min())
    V[:, 2] -= dz
    for b in bones:
        b.head = b.head - [0, 0, dz]
        b.tail = b.tail - [0, 0, dz]
    W = cr.skin_weights(V, bones)
    mat = textured_material("s3o_coat", tx.coat(seed, p.hue))
    ob = mesh_object(scene, "s3o_creature", V, F, tx.box_uv(V, F, tile=0.4 * p.body_length), mat)
    arm = bpy.data.armatures.new("s3o_creature_rig_data")
    rig = bpy.data.objects.new("s3o_creature_rig", arm)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    ebs = []
    for b in bones:
        eb = arm.edit_bones.new(b.name)
        eb.head, eb.tail, eb.roll = tuple(b.head), tuple(b.tail), 0.0
        eb.use_connect = False
        eb.use_deform = True
        if b.parent >= 0:
            eb.parent = ebs[b.parent]
        ebs.append(eb)
    bpy.ops.object.mode_set(mode="OBJECT")
    for j, b in enumerate(bones):
        vg = ob.vertex_groups.new(name=b.name)
        for n in np.nonzero(W[:, j] > 0)[0]:
            vg.add([int(n)], float(W[n, j]), "REPLACE")
    mod = ob.modifiers.new("s3o_armature", "ARMATURE")
    mod.object = rig
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    mod.use_deform_preserve_volume = False     # linear blend skinning, as the bundle's contract
    ob.parent = rig
    ob.matrix_parent_inverse = Matrix.Identity(4)
    return ob, rig, V, F, W


def _fcurve(action, path, index, group, frames, values):
    fc = action.fcurves.new(path, index=index, action_group=group)
    fc.keyframe_points.add(len(frames))
    fc.keyframe_points.foreach_set("co", np.stack([frames, values], 1).astype(np.float32).ravel())
    fc.keyframe_points.foreach_set("interpolation", np.ones(len(frames), np.int32))   # LINEAR
    fc.update()


def animate_creature(rig, bones, R, trans, frame_start=1):
    """Keyframes the walk cycle (R (T, B, 3, 3) world-axes rotations about each rest head,
    relative to the parent; trans (T, 3) of the rig) as one Action, with foreach_set.

    A pose bone's rotation is in its own rest axes: basis = Rrest^T R Rrest, where Rrest are the
    bone's rest axes in armature space (bone.matrix_local)."""
    T = len(R)
    frames = np.arange(frame_start, frame_start + T, dtype=float)
    action = bpy.data.actions.new("s3o_walk")
    rig.animation_data_create()
    rig.animation_data.action = action
    for j, b in enumerate(bones):
        pb = rig.pose.bones[b.name]
        pb.rotation_mode = "QUATERNION"
        rest = np.array(rig.data.bones[b.name].matrix_local)[:3, :3]
        q = np.zeros((T, 4))
        for t in range(T):
            q[t] = Matrix((rest.T @ R[t, j] @ rest).tolist()).to_quaternion()[:]
            if t and q[t] @ q[t - 1] < 0:      # keep the quaternion path continuous
                q[t] = -q[t]
        for i in range(4):
            _fcurve(action, f'pose.bones["{b.name}"].rotation_quaternion', i, b.name, frames, q[:, i])
    for i in range(3):
        _fcurve(action, "location", i, "s3o_rig", frames, trans[:, i])
    return action


def evaluated_world_vertices(ob):
    """(N, 3) vertices of the object after modifiers, in world space."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    co = np.zeros(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    M = np.array(ev.matrix_world)
    ev.to_mesh_clear()
    co = co.reshape(-1, 3).astype(np.float64)
    return co @ M[:3, :3].T + M[:3, 3]


def bone_world_transforms(rig, bones):
    """(B, 4, 4) world transforms taking each bone's rest geometry to its posed place, and (B,
    2, 3) posed heads and tails in world space."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = rig.evaluated_get(dg)
    Mw = np.array(ev.matrix_world)
    G = np.zeros((len(bones), 4, 4))
    ends = np.zeros((len(bones), 2, 3))
    for j, b in enumerate(bones):
        pb = ev.pose.bones[b.name]
        G[j] = Mw @ np.array(pb.matrix) @ np.linalg.inv(np.array(ev.data.bones[b.name].matrix_local))
        ends[j, 0] = (Mw @ np.r_[np.array(pb.head), 1.0])[:3]
        ends[j, 1] = (Mw @ np.r_[np.array(pb.tail), 1.0])[:3]
    return G, ends


def set_mesh_vertices(ob, V):
    ob.data.vertices.foreach_set("co", np.asarray(V, np.float32).ravel())
    ob.data.update()


def keyframe_camera(ob, frame):
    ob.keyframe_insert("location", frame=frame)
    ob.keyframe_insert("rotation_euler", frame=frame)
    ob.data.keyframe_insert("lens", frame=frame)
