"""The sidebar panel (View3D > Sidebar > S3O), in the order of the work."""
import bpy

from . import box as box_mod
from . import footage, jobs, native, phases, props
from .operators import PHASE_ITEMS, STATE, cache_root


class _Panel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "S3O"


class S3O_PT_main(_Panel, bpy.types.Panel):
    bl_idname = "S3O_PT_main"
    bl_label = "S3O"

    def draw(self, context):
        props.draw_native_status(self.layout, native.status())


class S3O_PT_footage(_Panel, bpy.types.Panel):
    bl_idname = "S3O_PT_footage"
    bl_label = "1. Footage"
    bl_parent_id = "S3O_PT_main"

    def draw(self, context):
        s = context.scene.s3o
        col = self.layout.column()
        col.label(text="Footage (video or frame folder)")
        col.prop(s, "footage", text="")
        col.prop(s, "mask_source", expand=True)
        if s.mask_source == "FILES":
            col.label(text="Masks (mask video or folder)")
            col.prop(s, "masks", text="")
        else:
            col.operator("s3o.mark_subject", icon="SELECT_SET")
            if s.box[2] > s.box[0] and s.box[3] > s.box[1]:
                col.label(text=f"Frame {s.box_frame}: ({s.box[0]:.0f}, {s.box[1]:.0f}) to "
                               f"({s.box[2]:.0f}, {s.box[3]:.0f})", icon="OBJECT_HIDDEN")
                row = col.row(align=True)
                op = row.operator("s3o.run_phase", text="Make Masks", icon="PLAY")
                op.phase = phases.MASKS_ONLY
                cam = context.scene.camera
                shown = cam is not None and cam.type == "CAMERA" and footage.masks_shown(cam.data)
                sub = row.row(align=True)
                sub.enabled = bool(s.made_masks)
                sub.operator("s3o.show_masks", text="Hide Masks" if shown else "Show Masks",
                             icon="HIDE_ON" if shown else "HIDE_OFF")
                row = col.row(align=True)
                row.operator("s3o.paint_corrections", icon="BRUSH_DATA")
                row.prop(s, "stroke_radius", text="Radius")
                strokes = s.strokes_list()
                col.label(text=box_mod.stroke_summary(strokes), icon="GREASEPENCIL")
                if strokes:
                    col.operator("s3o.clear_corrections", icon="X")
            else:
                col.label(text="Drag a box around the subject over the camera view.",
                          icon="INFO")
        col.prop(s, "fps")
        col.operator("s3o.import_footage", icon="FILE_MOVIE")
        if s.clip is not None:
            col.label(text=f"{s.clip.name}: {s.clip.frame_duration} frames, "
                           f"{s.clip.size[0]}x{s.clip.size[1]}", icon="SEQUENCE")


class S3O_PT_phases(_Panel, bpy.types.Panel):
    bl_idname = "S3O_PT_phases"
    bl_label = "2. Phases"
    bl_parent_id = "S3O_PT_main"

    def draw(self, context):
        s = context.scene.s3o
        layout = self.layout
        st = native.status()
        col = layout.column()
        col.prop(s, "working_size", text="Working Size")
        col.prop(s, "subject_size", text="Subject Size")
        col.prop(s, "flow", text="Flow")
        col.prop(s, "mesh_vertices", text="Vertices")
        col.prop(s, "merge_threshold", text="Granularity t_o")
        col.prop(s, "rest_prior", text="Rest Prior")
        col.prop(s, "texture", text="Texture")
        col.prop(s, "limb_plane", text="Limb Plane")
        col.prop(s, "midline_plane", text="Midline Plane")
        col.prop(s, "laplacian", text="Laplacian")
        col.prop(s, "near_by_image", text="Near Legs by Image")
        col.prop(s, "lift_hypotheses", text="Both Lifts")
        col.prop(s, "canonical_frame", text="Canonical Frame")
        col.prop(s, "threads")
        grid = layout.grid_flow(row_major=True, columns=2, even_columns=True, align=True)
        for ident, label, _ in PHASE_ITEMS:
            if ident == phases.MASKS_ONLY:
                continue  # in the footage panel, beside the box
            cell = grid.row()
            try:
                phases.plan(ident, st.phases)
                cell.enabled = st.ok
            except phases.PlanError:
                cell.enabled = False
            op = cell.operator("s3o.run_phase", text=label, icon="PLAY")
            op.phase = ident
        job = STATE.job
        if job is not None and not job.finished:
            snap = job.snapshot()
            box = layout.box()
            box.label(text=f"{snap['phase'] or snap['step']} ({snap['step_index'] + 1}/"
                           f"{snap['steps']})", icon="TIME")
            if hasattr(box, "progress"):  # Blender 4.0 and later
                box.progress(factor=snap["fraction"], text=f"{snap['fraction'] * 100:.0f}%")
            else:
                row = box.row()
                row.enabled = False
                row.prop(context.window_manager, "s3o_progress", slider=True)
            if snap["message"]:
                box.label(text=snap["message"])
            box.operator("s3o.cancel", icon="CANCEL")
        elif STATE.last:
            box = layout.box()
            failed = job is not None and job.state == jobs.FAILED
            box.alert = failed
            for i, line in enumerate(props.wrap(STATE.last, 44)):
                box.label(text=line, icon=("ERROR" if failed else "INFO") if i == 0 else "BLANK1")
        root = cache_root(context)
        layout.label(text="Cache: " + _short(root), icon="FILE_FOLDER")
        if not bpy.data.filepath:
            for i, line in enumerate(props.wrap("Save the .blend to keep the cache beside it.", 24)):
                layout.label(text=line, icon="INFO" if i == 0 else "BLANK1")


class S3O_PT_rig(_Panel, bpy.types.Panel):
    bl_idname = "S3O_PT_rig"
    bl_label = "3. Rig"
    bl_parent_id = "S3O_PT_main"

    def draw(self, context):
        s = context.scene.s3o
        col = self.layout.column()
        col.label(text="Bundle (reconstruction folder)")
        col.prop(s, "bundle", text="")
        col.prop(s, "anchor")
        col.prop(s, "build_after")
        op = col.operator("s3o.build_rig", icon="ARMATURE_DATA")
        op.bundle = s.bundle
        if STATE.last_rig:
            col.label(text="Last built: " + STATE.last_rig, icon="OUTLINER_OB_ARMATURE")


class S3O_PT_export(_Panel, bpy.types.Panel):
    bl_idname = "S3O_PT_export"
    bl_label = "4. Export"
    bl_parent_id = "S3O_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        col = self.layout.column(align=True)
        col.operator("s3o.export_glb", icon="EXPORT")
        col.operator("s3o.export_fbx", icon="EXPORT")


def _short(path, width=40):
    return path if len(path) <= width else "..." + path[-(width - 3):]


classes = (S3O_PT_main, S3O_PT_footage, S3O_PT_phases, S3O_PT_rig, S3O_PT_export)
