"""Operators: import footage, run phases (modal, worker thread), build the rig, export."""
import os

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from . import bundle as bundle_mod
from . import cache, export, footage, jobs, native, phases, props, rig

PHASE_ITEMS = [
    ("preprocess", "Preprocess", "Masks cleaned, optical flow computed and cached"),
    ("coarse", "Coarse", "Skeleton and coarse shape (runs preprocessing first if needed)"),
    ("fine", "Fine", "Motion and fine shape (runs the earlier phases first if needed)"),
    ("all", "All", "Every phase, then the rig"),
]


class RunState:
    """The one job the interface watches, and what the last one ended with (for the panel)."""

    def __init__(self):
        self.job = None
        self.target = ""
        self.bundle_dir = None
        self.last = ""          # one line: how the last run ended
        self.last_rig = ""

    @property
    def running(self):
        return self.job is not None and not self.job.finished

    def cancel_and_wait(self, timeout=5.0):
        if self.job is not None and self.job.alive:
            self.job.cancel()
            self.job.wait(timeout)


STATE = RunState()


def cache_root(context):
    prefs = props.preferences(context)
    return cache.default_root(bpy.data.filepath, prefs.cache_dir if prefs else "")


def make_job(context, target):
    """A job for the scene's inputs and settings (raises phases.PlanError with a sentence)."""
    st = native.status()
    if not st.ok:
        raise phases.PlanError(st.message)
    s = context.scene.s3o
    return phases.make_job(st.module, target, bpy.path.abspath(s.footage),
                           bpy.path.abspath(s.masks), s.native_settings(), cache_root(context),
                           offered=st.phases)


def _redraw(context):
    wm = context.window_manager
    for win in wm.windows:
        for area in win.screen.areas:
            if area.type in ("VIEW_3D", "STATUSBAR", "PREFERENCES"):
                area.tag_redraw()


def _rig_name(context, bundle_path):
    s = context.scene.s3o
    if s.footage:
        return footage.clip_name(bpy.path.abspath(s.footage))
    base = os.path.basename(os.path.normpath(bundle_path))
    return "Rig" if base.split("-")[0] in phases.TARGETS + ("reconstruct",) else base


class S3O_OT_import_footage(bpy.types.Operator):
    """Load the footage as a movie clip and set the scene's frame range and rate from it"""
    bl_idname = "s3o.import_footage"
    bl_label = "Import Footage"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s = context.scene.s3o
        if not s.footage:
            self.report({"ERROR"}, "Choose the footage (a video file or a folder of frames) first.")
            return {"CANCELLED"}
        path = phases.input_path(bpy.path.abspath(s.footage))
        try:
            clip = footage.load_clip(path)
        except footage.FootageError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        footage.apply_clip(context.scene, clip, s.fps if s.fps > 0 else 24.0)
        s.clip = clip
        if context.scene.camera is not None and context.scene.camera.type == "CAMERA":
            footage.show_behind(context.scene.camera.data, clip)
        self.report({"INFO"}, f"Imported {clip.frame_duration} frames of {clip.size[0]}x"
                              f"{clip.size[1]} as {clip.name}.")
        return {"FINISHED"}


class S3O_OT_run_phase(bpy.types.Operator):
    """Run a phase in the background with progress; Esc cancels. Finished phases are cached"""
    bl_idname = "s3o.run_phase"
    bl_label = "Run Phase"
    bl_options = {"REGISTER"}  # long phases are not undo steps; the rig they lead to is

    phase: EnumProperty(name="Phase", items=PHASE_ITEMS, default="all")

    _timer = None

    @classmethod
    def poll(cls, context):
        if STATE.running:
            cls.poll_message_set("A phase is running already.")
            return False
        if not native.status().ok:
            cls.poll_message_set(native.status().message)
            return False
        return True

    def _begin(self, context):
        try:
            job, bundle_dir = make_job(context, self.phase)
        except (phases.PlanError, OSError) as e:
            self.report({"ERROR"}, str(e))
            return False
        STATE.job, STATE.target, STATE.bundle_dir, STATE.last = job, self.phase, bundle_dir, ""
        context.window_manager.s3o_progress = 0.0
        return True

    def execute(self, context):
        """Without a window (scripts, -b): run to the end in this thread."""
        if not self._begin(context):
            return {"CANCELLED"}
        STATE.job.run()
        return self._finish(context)

    def invoke(self, context, event):
        if context.window is None or bpy.app.background:
            return self.execute(context)
        if not self._begin(context):
            return {"CANCELLED"}
        STATE.job.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        self._show(context)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = STATE.job
        if event.type == "ESC" and event.value == "PRESS":
            job.cancel()
            return {"RUNNING_MODAL"}
        if event.type == "TIMER":
            if job.finished and not job.alive:
                context.window_manager.event_timer_remove(self._timer)
                self._timer = None
                if context.workspace is not None:
                    context.workspace.status_text_set(None)
                return self._finish(context)
            self._show(context)
        return {"PASS_THROUGH"}

    def _show(self, context):
        snap = STATE.job.snapshot()
        context.window_manager.s3o_progress = snap["fraction"] * 100.0
        if context.workspace is not None:
            context.workspace.status_text_set(STATE.job.status_line())
        _redraw(context)

    def _finish(self, context):
        job = STATE.job
        snap = job.snapshot()
        wm = context.window_manager
        wm.s3o_progress = snap["fraction"] * 100.0
        if snap["state"] == jobs.DONE:
            cached = f" ({', '.join(snap['from_cache'])} from the cache)" if snap["from_cache"] else ""
            STATE.last = f"{STATE.target} done in {snap['seconds']:.1f} s{cached}."
            last = job.results.get(job.steps[-1].name) if job.steps else None
            bundle_dir = (last or {}).get("bundle") if isinstance(last, dict) else None
            bundle_dir = bundle_dir or STATE.bundle_dir
            self.report({"INFO"}, "S3O " + STATE.last)
            if bundle_dir and bundle_mod.is_bundle(bundle_dir):
                context.scene.s3o.bundle = bundle_dir
                if context.scene.s3o.build_after:
                    # True: push an undo step for the rig, as a click on Build Rig would.
                    bpy.ops.s3o.build_rig("EXEC_DEFAULT", True, bundle=bundle_dir)
            _redraw(context)
            return {"FINISHED"}
        if snap["state"] == jobs.CANCELLED:
            STATE.last = f"{STATE.target} cancelled after {snap['seconds']:.1f} s."
            self.report({"WARNING"}, "S3O " + STATE.last)
        else:
            STATE.last = snap["error"]
            self.report({"ERROR"}, snap["error"])
        _redraw(context)
        return {"CANCELLED"}


class S3O_OT_cancel(bpy.types.Operator):
    """Stop the running phase (the same as Esc)"""
    bl_idname = "s3o.cancel"
    bl_label = "Cancel"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return STATE.running

    def execute(self, context):
        STATE.job.cancel()
        return {"FINISHED"}


class S3O_OT_build_rig(bpy.types.Operator):
    """Build mesh, armature, skin weights, action and camera from a reconstruction bundle"""
    bl_idname = "s3o.build_rig"
    bl_label = "Build Rig"
    bl_options = {"REGISTER", "UNDO"}

    bundle: StringProperty(name="Bundle", subtype="DIR_PATH",
                           description="Bundle folder; empty takes the one in the panel")
    anchor: EnumProperty(name="World", items=props.ANCHOR_ITEMS, default="ROOT")

    def invoke(self, context, event):
        self.anchor = context.scene.s3o.anchor
        return self.execute(context)

    def execute(self, context):
        s = context.scene.s3o
        path = bpy.path.abspath(self.bundle or s.bundle)
        if not path:
            self.report({"ERROR"}, "Choose a bundle folder first.")
            return {"CANCELLED"}
        try:
            b = bundle_mod.read_bundle(path)
        except bundle_mod.BundleError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        clip = s.clip
        if clip is None and s.footage:
            try:
                clip = footage.load_clip(phases.input_path(bpy.path.abspath(s.footage)))
                s.clip = clip
            except footage.FootageError as e:
                self.report({"WARNING"}, f"{e} The rig is built without the footage.")
        r = rig.build(context, b, name=_rig_name(context, path), anchor=self.anchor, clip=clip)
        STATE.last_rig = r.name
        self.report({"INFO"}, f"Built {r.name}: {b.bone_count} bones, {b.frame_count} frames, "
                              f"{len(b.vertices)} vertices in {r.seconds['total']:.2f} s.")
        return {"FINISHED"}


class _ExportRig:
    @classmethod
    def poll(cls, context):
        if rig.find(context.active_object) is None:
            cls.poll_message_set("Select a rig built by S3O first.")
            return False
        return True

    def execute(self, context):
        arm, mesh, cam = rig.find(context.active_object)
        try:
            path = self.writer(context, arm, mesh, cam, self.filepath)
        except export.ExportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Wrote {path}.")
        return {"FINISHED"}


class S3O_OT_export_glb(_ExportRig, bpy.types.Operator, ExportHelper):
    """Export the active S3O rig, its animation and camera to glTF binary (.glb)"""
    bl_idname = "s3o.export_glb"
    bl_label = "Export glTF (.glb)"
    filename_ext = ".glb"
    filter_glob: StringProperty(default="*.glb", options={"HIDDEN"})

    @staticmethod
    def writer(*args):
        return export.export_glb(*args)


class S3O_OT_export_fbx(_ExportRig, bpy.types.Operator, ExportHelper):
    """Export the active S3O rig, baked on every frame, to FBX"""
    bl_idname = "s3o.export_fbx"
    bl_label = "Export FBX"
    filename_ext = ".fbx"
    filter_glob: StringProperty(default="*.fbx", options={"HIDDEN"})

    @staticmethod
    def writer(*args):
        return export.export_fbx(*args)


class S3O_OT_check_native(bpy.types.Operator):
    """Look for the native module again (after scripts/setup built it)"""
    bl_idname = "s3o.check_native"
    bl_label = "Check Native Module"
    bl_options = {"REGISTER"}

    def execute(self, context):
        st = native.status(refresh=True)
        self.report({"INFO"} if st.ok else {"WARNING"}, st.message)
        _redraw(context)
        return {"FINISHED"}


classes = (S3O_OT_import_footage, S3O_OT_run_phase, S3O_OT_cancel, S3O_OT_build_rig,
           S3O_OT_export_glb, S3O_OT_export_fbx, S3O_OT_check_native)
