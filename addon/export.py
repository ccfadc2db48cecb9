"""Export of a rig (armature, mesh, camera and their animation) to glTF binary and FBX.

Options are passed only when this Blender's exporter has them, so the same call works on 3.4
and 4.x. Files are written under a temporary name and renamed, so a file that exists is whole.
"""
import os

import addon_utils
import bpy


class ExportError(Exception):
    """An export could not be written; one sentence."""


GLTF_OPTIONS = {
    "export_format": "GLB",
    "use_selection": True,
    "export_animations": True,
    "export_skins": True,
    "export_all_influences": False,      # top-4 weights, renormalised: what glTF viewers take
    "export_cameras": True,
    "export_lights": False,
    "export_force_sampling": True,
    "export_frame_range": True,
    "export_frame_step": 1,
    "export_nla_strips": False,          # 3.4: every assigned action merged into one animation
    "export_anim_single_armature": False,  # 3.4: not every action matching the bones
    "export_animation_mode": "ACTIVE_ACTIONS",  # 4.x name for the same choice
    "export_optimize_animation_size": False,
    "export_def_bones": False,
    "export_current_frame": False,
    "export_apply": False,
    "export_materials": "NONE",
    "export_yup": True,
}

FBX_OPTIONS = {
    "use_selection": True,
    "object_types": {"ARMATURE", "MESH", "CAMERA"},
    "add_leaf_bones": False,
    "bake_anim": True,
    "bake_anim_use_all_bones": True,
    "bake_anim_use_nla_strips": False,
    "bake_anim_use_all_actions": False,
    "bake_anim_force_startend_keying": True,
    "bake_anim_step": 1.0,
    "bake_anim_simplify_factor": 0.0,    # no key reduction
    "use_armature_deform_only": False,
    "path_mode": "AUTO",
}


def _operator(module, op):
    if not hasattr(bpy.ops.export_scene, op):
        addon_utils.enable(module, default_set=False)
    if not hasattr(bpy.ops.export_scene, op):
        raise ExportError(f"Blender's exporter add-on {module} is not available.")
    return getattr(bpy.ops.export_scene, op)


def _supported(op_fn, options):
    names = set(op_fn.get_rna_type().properties.keys())
    return {k: v for k, v in options.items() if k in names}


def _select(context, objects):
    if context.view_layer.objects.active is not None and \
            context.view_layer.objects.active.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    for ob in context.view_layer.objects:
        ob.select_set(False)
    for ob in objects:
        if ob is not None:
            ob.hide_set(False)
            ob.select_set(True)
    context.view_layer.objects.active = objects[0]


def _write(context, objects, filepath, module, op, options, ext):
    filepath = os.path.abspath(filepath)
    folder = os.path.dirname(filepath)
    if not os.path.isdir(folder):
        raise ExportError(f"The folder {folder} for {os.path.basename(filepath)} does not exist.")
    fn = _operator(module, op)
    _select(context, objects)
    tmp = os.path.join(folder, "." + os.path.basename(filepath) + ".partial" + ext)
    try:
        result = fn(filepath=tmp, **_supported(fn, options))
    except RuntimeError as e:
        raise ExportError(f"Blender could not write {filepath} ({str(e).strip()}).") from None
    if "FINISHED" not in result or not os.path.exists(tmp) or os.path.getsize(tmp) == 0:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise ExportError(f"Blender wrote nothing to {filepath}.")
    os.replace(tmp, filepath)
    return filepath


def export_glb(context, armature, mesh, camera, filepath):
    """filepath.glb with the skinned mesh, its top-4 weights, one animation and the camera."""
    scene = context.scene
    frame = scene.frame_current
    try:
        return _write(context, [armature, mesh, camera], filepath, "io_scene_gltf2", "gltf",
                      GLTF_OPTIONS, ".glb")
    finally:
        scene.frame_set(frame)


def export_fbx(context, armature, mesh, camera, filepath):
    """filepath.fbx, baked on every frame, without leaf bones and without key reduction."""
    scene = context.scene
    frame = scene.frame_current
    try:
        return _write(context, [armature, mesh, camera], filepath, "io_scene_fbx", "fbx",
                      FBX_OPTIONS, ".fbx")
    finally:
        scene.frame_set(frame)
