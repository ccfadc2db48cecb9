"""Operators: import footage, run phases (modal, worker thread), build the rig, export."""
import json
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatVectorProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from . import box as box_mod
from . import bundle as bundle_mod
from . import cache, export, footage, jobs, native, phases, props, rig

PHASE_ITEMS = [
    ("preprocess", "Preprocess", "Masks cleaned, optical flow computed and cached"),
    ("coarse", "Coarse", "Skeleton and coarse shape (runs preprocessing first if needed)"),
    ("fine", "Fine", "Motion and fine shape (runs the earlier phases first if needed)"),
    ("all", "All", "Every phase, then the rig"),
    (phases.MASKS_ONLY, "Make Masks", "Only the masks from the box and the corrections, shown over "
                                      "the footage to check them"),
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
                           offered=st.phases, box=s.box_or_none(), box_frame=s.box_frame,
                           strokes=s.strokes_list() if s.mask_source == "BOX" else None)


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


def footage_size(context):
    """The footage's (width, height) in pixels: the imported clip's, else the render size."""
    s = context.scene.s3o
    if s.clip is not None and s.clip.size[0] > 0:
        return int(s.clip.size[0]), int(s.clip.size[1])
    r = context.scene.render
    return int(r.resolution_x), int(r.resolution_y)


def camera_frame_rect(context, region, rv3d):
    """(left, bottom, right, top) of the scene camera's frame in the region (ValueError)."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d
    cam = context.scene.camera
    if cam is None or cam.type != "CAMERA":
        raise ValueError("The scene has no camera; import the footage first.")
    if rv3d is None or rv3d.view_perspective != "CAMERA":
        raise ValueError("Look through the camera (Numpad 0) to mark the subject over the footage.")
    corners = [cam.matrix_world @ v for v in cam.data.view_frame(scene=context.scene)]
    return box_mod.frame_rect([location_3d_to_region_2d(region, rv3d, c) for c in corners])


def current_footage_frame(context):
    """The footage frame (0-based) the scene shows now."""
    return max(context.scene.frame_current - context.scene.frame_start, 0)


class _CameraViewModal:
    """What Mark Subject and Paint Corrections share: a modal drag over the camera view of a
    3D view, drawn in its region as it goes. Subclasses give _draw(context)."""

    _handle = None

    def _begin_modal(self, context, doing, status):
        """Enters the modal ({"RUNNING_MODAL"}), or reports why it cannot ({"CANCELLED"})."""
        if context.area is None or context.area.type != "VIEW_3D":
            self.report({"ERROR"}, f"{doing} in a 3D view looking through the camera.")
            return {"CANCELLED"}
        self._region = next((r for r in context.area.regions if r.type == "WINDOW"), None)
        if not self._measure(context):
            return {"CANCELLED"}
        self._handle = bpy.types.SpaceView3D.draw_handler_add(self._draw, (context,), "WINDOW",
                                                              "POST_PIXEL")
        context.window_manager.modal_handler_add(self)
        context.workspace.status_text_set(status)
        return {"RUNNING_MODAL"}

    def _measure(self, context):
        """The camera frame's rect in the region (False, reported, when it is not in view).
        Measured again as a drag starts: the view's matrices are those of its last redraw,
        which a frame change since invoke may not have had."""
        try:
            self._rect = camera_frame_rect(context, self._region,
                                           context.area.spaces.active.region_3d)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return False
        return True

    def _mouse(self, event):
        return (event.mouse_x - self._region.x, event.mouse_y - self._region.y)

    def _end_modal(self, context):
        if self._handle is not None:
            bpy.types.SpaceView3D.draw_handler_remove(self._handle, "WINDOW")
            self._handle = None
        context.workspace.status_text_set(None)
        context.area.tag_redraw()


class S3O_OT_mark_subject(_CameraViewModal, bpy.types.Operator):
    """Drag a rectangle around the subject over the camera view, on the current frame; the
    masks are then made from it (right-click or Esc cancels)"""
    bl_idname = "s3o.mark_subject"
    bl_label = "Mark Subject"
    bl_options = {"REGISTER", "UNDO"}

    box: FloatVectorProperty(name="Box", size=4, default=(0.0, 0.0, 0.0, 0.0),
                             description="x0, y0, x1, y1 in footage pixels (set by dragging)")
    frame: IntProperty(name="Frame", default=-1, min=-1,
                       description="Footage frame (0-based) of the box; -1: the current one")

    def execute(self, context):
        s = context.scene.s3o
        try:
            x0, y0, x1, y1 = phases.check_box(self.box)
        except phases.PlanError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        w, h = footage_size(context)
        if w > 0 and h > 0 and (x0 >= w or y0 >= h or x1 <= 0 or y1 <= 0):
            self.report({"ERROR"}, f"The box lies outside the {w}x{h} footage.")
            return {"CANCELLED"}
        frame = self.frame if self.frame >= 0 else current_footage_frame(context)
        s.box, s.box_frame, s.mask_source = (x0, y0, x1, y1), frame, "BOX"
        self.report({"INFO"}, f"Subject marked on frame {frame}: ({x0:.0f}, {y0:.0f}) to "
                              f"({x1:.0f}, {y1:.0f}); the phases make the masks from it.")
        return {"FINISHED"}

    def invoke(self, context, event):
        self._start, self._end = None, None
        return self._begin_modal(context, "Mark the subject",
                                 "Drag a rectangle around the subject; Esc cancels.")

    def modal(self, context, event):
        context.area.tag_redraw()
        if event.type in {"ESC", "RIGHTMOUSE"}:
            self._end_modal(context)
            return {"CANCELLED"}
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            if not self._measure(context):
                self._end_modal(context)
                return {"CANCELLED"}
            self._start = self._end = self._mouse(event)
        elif event.type == "MOUSEMOVE" and self._start is not None:
            self._end = self._mouse(event)
        elif event.type == "LEFTMOUSE" and event.value == "RELEASE" and self._start is not None:
            self._end_modal(context)
            try:
                self.box = box_mod.drag_to_box(self._start, self._mouse(event), self._rect,
                                               footage_size(context))
            except ValueError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            self.frame = -1
            return self.execute(context)
        return {"RUNNING_MODAL"}

    def _draw(self, context):
        if self._start is None or self._end is None:
            return
        import gpu
        from gpu_extras.batch import batch_for_shader
        (xa, ya), (xb, yb) = self._start, self._end
        shader = gpu.shader.from_builtin("2D_UNIFORM_COLOR")
        batch = batch_for_shader(shader, "LINE_LOOP",
                                 {"pos": [(xa, ya), (xb, ya), (xb, yb), (xa, yb)]})
        shader.bind()
        shader.uniform_float("color", (1.0, 0.8, 0.1, 1.0))
        batch.draw(shader)


FRAME_KEYS = {"LEFT_ARROW", "RIGHT_ARROW", "UP_ARROW", "DOWN_ARROW"}


class S3O_OT_paint_corrections(_CameraViewModal, bpy.types.Operator):
    """Paint over the camera view where the masks made from the box are wrong, on any frame
    (the arrow keys change frames while painting): drag to mark subject, Ctrl-drag to mark
    background; Enter keeps the strokes, Esc drops the ones painted now. The masks are made
    again with them"""
    bl_idname = "s3o.paint_corrections"
    bl_label = "Paint Corrections"
    bl_options = {"REGISTER", "UNDO"}

    strokes: StringProperty(name="Strokes", default="",
                            description="Strokes to add (JSON, box.drag_to_stroke's form); set by "
                                        "painting")

    def execute(self, context):
        s = context.scene.s3o
        try:
            new = json.loads(self.strokes or "[]")
            phases.check_strokes(new)
        except (ValueError, phases.PlanError) as e:
            self.report({"ERROR"}, f"The strokes are not strokes: {e}")
            return {"CANCELLED"}
        w, h = footage_size(context)
        for st in new:
            if any(not (0 <= u <= w and 0 <= v <= h) for u, v in st["points"]):
                self.report({"ERROR"}, f"A stroke on frame {st['frame']} reaches outside the "
                                       f"{w}x{h} footage.")
                return {"CANCELLED"}
        s.set_strokes(s.strokes_list() + new)
        self.report({"INFO"}, f"{len(new)} correction{'' if len(new) == 1 else 's'} added: "
                              f"{box_mod.stroke_summary(s.strokes_list())}.")
        return {"FINISHED"}

    def invoke(self, context, event):
        self._points, self._foreground, self._new = None, True, []
        return self._begin_modal(context, "Paint corrections",
                                 "Drag: subject; Ctrl-drag: background; arrow keys: another "
                                 "frame; Enter keeps the strokes, Esc drops them.")

    def _radius_region(self, context):
        left, _, right, _ = self._rect
        return context.scene.s3o.stroke_radius * (right - left) / max(footage_size(context)[0], 1)

    def modal(self, context, event):
        context.area.tag_redraw()
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            self._end_modal(context)
            return {"CANCELLED"}
        if event.type in {"RET", "NUMPAD_ENTER", "SPACE"} and event.value == "PRESS":
            self._end_modal(context)
            if not self._new:
                return {"CANCELLED"}
            self.strokes = json.dumps(self._new)
            return self.execute(context)
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            if not self._measure(context):
                self._end_modal(context)
                return {"CANCELLED"}
            self._points, self._foreground = [self._mouse(event)], not event.ctrl
        elif event.type == "MOUSEMOVE" and self._points is not None:
            self._points.append(self._mouse(event))
        elif event.type == "LEFTMOUSE" and event.value == "RELEASE" and self._points is not None:
            try:
                self._new.append(box_mod.drag_to_stroke(
                    self._points, self._rect, footage_size(context), self._radius_region(context),
                    current_footage_frame(context), self._foreground))
            except ValueError as e:
                self.report({"WARNING"}, str(e))
            self._points = None
        elif event.type in FRAME_KEYS and self._points is None:
            return {"PASS_THROUGH"}  # to the frame change; the camera view stays as it is
        return {"RUNNING_MODAL"}

    def _draw(self, context):
        import gpu
        from gpu_extras.batch import batch_for_shader
        frame, size = current_footage_frame(context), footage_size(context)
        lines = [box_mod.stroke_to_region(st, self._rect, size) + (st["foreground"],)
                 for st in context.scene.s3o.strokes_list() + self._new if st["frame"] == frame]
        if self._points:
            lines.append((self._points, self._radius_region(context), self._foreground))
        # The polyline shader draws wide lines everywhere (the plain one's width is the
        # driver's to honour); its name lost "3D_" in Blender 4.
        shader = None
        for name in ("3D_POLYLINE_UNIFORM_COLOR", "POLYLINE_UNIFORM_COLOR"):
            try:
                shader = gpu.shader.from_builtin(name)
                break
            except (ValueError, KeyError):
                continue
        if shader is None:
            return
        gpu.state.blend_set("ALPHA")
        shader.bind()
        shader.uniform_float("viewportSize", (self._region.width, self._region.height))
        for pts, radius, fg in lines:
            if len(pts) == 1:
                pts = [pts[0], (pts[0][0] + 1, pts[0][1])]
            shader.uniform_float("lineWidth", max(2 * radius, 1.0))
            shader.uniform_float("color", (0.2, 0.9, 0.3, 0.6) if fg else (0.95, 0.2, 0.2, 0.6))
            batch_for_shader(shader, "LINE_STRIP", {"pos": [(x, y, 0.0) for x, y in pts]}).draw(shader)
        gpu.state.blend_set("NONE")


class S3O_OT_clear_corrections(bpy.types.Operator):
    """Drop the painted corrections: of the current frame, or of every frame"""
    bl_idname = "s3o.clear_corrections"
    bl_label = "Clear Corrections"
    bl_options = {"REGISTER", "UNDO"}

    all_frames: BoolProperty(name="All Frames", default=True,
                             description="Drop the strokes of every frame, not only this one's")

    def execute(self, context):
        s = context.scene.s3o
        before = s.strokes_list()
        frame = current_footage_frame(context)
        kept = [] if self.all_frames else [st for st in before if st.get("frame") != frame]
        s.set_strokes(kept)
        self.report({"INFO"}, f"Dropped {len(before) - len(kept)} correction"
                              f"{'' if len(before) - len(kept) == 1 else 's'}.")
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
            note = phases.canonical_note(last)
            if note:
                STATE.last += " " + note
            bundle_dir = (last or {}).get("bundle") if isinstance(last, dict) else None
            bundle_dir = bundle_dir or STATE.bundle_dir
            self.report({"INFO"}, "S3O " + STATE.last)
            made = job.results.get(phases.MASKS_STEP)
            if isinstance(made, dict) and made.get("masks"):
                context.scene.s3o.made_masks = made["masks"]
                if STATE.target == phases.MASKS_ONLY:
                    show_made_masks(context, self)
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


def show_made_masks(context, op):
    """The masks the last run made, over the camera view (False, reported, when it cannot)."""
    cam = context.scene.camera
    if cam is None or cam.type != "CAMERA":
        op.report({"ERROR"}, "The scene has no camera to show the masks in; import the footage "
                             "first.")
        return False
    try:
        footage.show_masks(cam.data, context.scene.s3o.made_masks)
    except footage.FootageError as e:
        op.report({"ERROR"}, str(e))
        return False
    return True


class S3O_OT_show_masks(bpy.types.Operator):
    """Show the masks made from the box over the camera view, or take them away when shown:
    the mask as a veil of white over the footage, so that what to correct shows"""
    bl_idname = "s3o.show_masks"
    bl_label = "Show Masks"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        cam = context.scene.camera
        if cam is not None and cam.type == "CAMERA" and footage.masks_shown(cam.data):
            footage.hide_masks(cam.data)
            return {"FINISHED"}
        if not context.scene.s3o.made_masks:
            self.report({"ERROR"}, "No masks made yet: Make Masks first.")
            return {"CANCELLED"}
        return {"FINISHED"} if show_made_masks(context, self) else {"CANCELLED"}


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
        hidden = hide_enclosing(context, r.mesh)
        note = (f" Hid {', '.join(hidden)}, which enclosed it (it is still in the scene)."
                if hidden else "")
        self.report({"INFO"}, f"Built {r.name}: {b.bone_count} bones, {b.frame_count} frames, "
                              f"{len(b.vertices)} vertices in {r.seconds['total']:.2f} s.{note}")
        return {"FINISHED"}


def _world_box(ob):
    from mathutils import Vector
    pts = [ob.matrix_world @ Vector(c) for c in ob.bound_box]
    return (tuple(min(p[i] for p in pts) for i in range(3)),
            tuple(max(p[i] for p in pts) for i in range(3)))


def hide_enclosing(context, mesh_ob):
    """Hide (in the viewport, undoably) the other visible meshes whose bounding box holds the
    whole rig, such as a new scene's default cube, which would hide the rig from every view.
    Returns their names."""
    if mesh_ob is None:
        return []
    (lo, hi) = _world_box(mesh_ob)
    hidden = []
    for ob in context.view_layer.objects:
        if ob.type != "MESH" or ob.get(rig.PROP_ROLE) or not ob.visible_get():
            continue
        olo, ohi = _world_box(ob)
        if all(olo[i] <= lo[i] and ohi[i] >= hi[i] for i in range(3)):
            ob.hide_set(True)
            hidden.append(ob.name)
    return hidden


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
           S3O_OT_export_glb, S3O_OT_export_fbx, S3O_OT_check_native, S3O_OT_mark_subject,
           S3O_OT_paint_corrections, S3O_OT_clear_corrections, S3O_OT_show_masks)
