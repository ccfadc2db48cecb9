"""Settings the panel shows: per scene (inputs, phase settings, rig choices) and preferences."""
import json

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

from . import native

ANCHOR_ITEMS = [
    ("ROOT", "Root Fixed", "The subject's root stays put and the camera moves around it"),
    ("CAMERA", "Camera Fixed", "The camera stays where it is at the first frame and the root moves"),
]
MASK_SOURCE_ITEMS = [
    ("FILES", "Mask Files", "Masks given as a folder of images or a mask video"),
    ("BOX", "Box", "Masks made from a rectangle dragged around the subject on one frame"),
]
FLOW_ITEMS = [
    ("dis", "DIS", "OpenCV's dense inverse search optical flow"),
    ("farneback", "Farneback", "OpenCV's Farneback optical flow"),
    ("deepflow", "DeepFlow", "OpenCV contrib's DeepFlow (slower)"),
    ("pcaflow", "PCAFlow", "OpenCV contrib's PCAFlow"),
    ("tvl1", "TV-L1", "OpenCV contrib's dual TV-L1 optical flow (slowest)"),
]


class S3OSceneSettings(bpy.types.PropertyGroup):
    footage: StringProperty(
        name="Footage", subtype="FILE_PATH",
        description="A video file, or a folder of frames (pick any frame in it)")
    masks: StringProperty(
        name="Masks", subtype="FILE_PATH",
        description="A mask video, or a folder of mask images (pick any mask in it)")
    mask_source: EnumProperty(name="Masks From", items=MASK_SOURCE_ITEMS, default="FILES",
                              description="Where the subject's masks come from")
    box: FloatVectorProperty(name="Box", size=4, default=(0.0, 0.0, 0.0, 0.0), min=0.0,
                             description="The subject's box x0, y0, x1, y1 in pixels of the "
                                         "footage (top-left origin), made by Mark Subject")
    box_frame: IntProperty(name="Box Frame", default=0, min=0,
                           description="The footage frame (0-based) the box is drawn on")
    strokes: StringProperty(
        name="Strokes", default="[]", options={"HIDDEN"},
        description="Corrections of the masks made from the box, painted by Paint Corrections "
                    "(JSON: frame, points and radius in footage pixels, subject or background)")
    made_masks: StringProperty(
        name="Made Masks", subtype="DIR_PATH", options={"HIDDEN"},
        description="The folder of the masks the last run made from the box (Show Masks)")
    stroke_radius: FloatProperty(
        name="Brush Radius", default=6.0, min=0.5, max=200.0, precision=1,
        description="Radius in footage pixels of the brush Paint Corrections paints with")
    clip: PointerProperty(name="Clip", type=bpy.types.MovieClip,
                          description="The footage as a movie clip (made by Import Footage)")
    fps: FloatProperty(name="Frame Rate", default=0.0, min=0.0, max=1000.0,
                       description="Frames per second of a frame folder; 0 reads it from the video "
                                   "(24 for a folder)")
    working_size: IntProperty(name="Working Resolution", default=480, min=64, max=4096,
                              description="Long side in pixels the phases work at")
    subject_size: IntProperty(name="Subject Size", default=55, min=0, max=4096,
                              description="Where the subject is smaller than this many pixels "
                                          "across, the phases work at a higher resolution (up to "
                                          "the footage's own); 0 never raises it")
    flow: EnumProperty(name="Optical Flow", items=FLOW_ITEMS, default="dis")
    mesh_vertices: IntProperty(name="Mesh Resolution", default=2000, min=100, max=200000,
                               description="About how many vertices the reconstructed mesh has")
    merge_threshold: FloatProperty(
        name="Skeleton Granularity (t_o)", default=0.99, min=0.5, max=0.999, precision=3,
        description="Bones whose motion agrees above this cosine similarity merge; lower gives "
                    "fewer bones (the paper shows 0.99, 0.95, 0.90)")
    rest_prior: FloatProperty(
        name="Rest Prior", default=0.0, min=0.0, max=100.0, precision=1,
        description="Hold each bone near its rest pose where the footage does not show it move "
                    "(steadier legs at some cost in fit; 0 is off, 4 is a moderate hold)")
    texture: FloatProperty(
        name="Texture", default=10.0, min=0.0, max=1000.0, precision=1,
        description="Weight of the footage's colours in the motion and shape fit, which tracks "
                    "what the outline cannot show (a turning head); 0 is off")
    limb_plane: FloatProperty(
        name="Limb Plane", default=15.0, min=0.0, max=1000.0, precision=1,
        description="Hold the mirrored limbs to bending in the body's plane of symmetry, which the "
                    "outline of a side view cannot see; 0 is off")
    midline_plane: FloatProperty(
        name="Midline Plane", default=0.0, min=0.0, max=1000.0, precision=1,
        description="Hold the bones without a mirror (spine, neck, head, tail) to bending in the "
                    "body's plane of symmetry, as Limb Plane does the limbs; 0, the default, is off")
    laplacian: FloatProperty(
        name="Laplacian", default=8.0, min=0.0, max=1000.0, precision=1,
        description="Hold the mesh smooth while the fit refines it: lower lets the fit follow the "
                    "footage more freely but fold and crease the surface (8 is the default, 1 "
                    "crumples it)")
    near_by_image: BoolProperty(
        name="Near Legs by Image", default=False,
        description="When lifting the outline's skeleton to 3D, put nearer the camera the leg of "
                    "each mirrored pair whose foot is lower and whose branch is longer in the "
                    "image; off by default (worse on average), for a clip where the wrong leg "
                    "comes out nearer")
    lift_hypotheses: BoolProperty(
        name="Both Lifts", default=True,
        description="Where the image and the order found disagree on which leg of a mirrored pair "
                    "is nearer the camera, fit from both and keep the one that matches the footage "
                    "better; the fine phase then takes about twice as long")
    canonical_frame: IntProperty(
        name="Canonical Frame", default=-1, min=-1,
        description="The footage frame (0-based) whose outline the coarse phase lifts to the 3D "
                    "skeleton; -1 chooses it among the side views. That one frame decides much of "
                    "the rig: when the legs come out wrong, try another of the side views the last "
                    "run names")
    threads: IntProperty(name="Threads", default=0, min=0, max=256,
                         description="Worker threads for the native phases; 0 uses every core")
    bundle: StringProperty(name="Bundle", subtype="DIR_PATH",
                           description="A reconstruction bundle folder to build the rig from")
    anchor: EnumProperty(name="World", items=ANCHOR_ITEMS, default="ROOT",
                         description="What stays fixed in the Blender world")
    build_after: BoolProperty(name="Build Rig When Done", default=True,
                              description="Build the rig as soon as a phase writes a bundle")

    def box_or_none(self):
        """The box when the masks come from one, else None."""
        return tuple(self.box) if self.mask_source == "BOX" else None

    def strokes_list(self):
        """The painted strokes (a list of dicts, box.drag_to_stroke's form); [] when the
        property holds none or was edited into something that is not JSON."""
        try:
            value = json.loads(self.strokes or "[]")
        except ValueError:
            return []
        return value if isinstance(value, list) else []

    def set_strokes(self, strokes):
        self.strokes = json.dumps(list(strokes), separators=(",", ":"))

    def native_settings(self):
        """Keyword settings for the phases (see phases.py)."""
        return {"working_size": self.working_size, "subject_size": self.subject_size,
                "fps": self.fps if self.fps > 0 else None,
                "flow": self.flow, "threads": self.threads, "mesh_vertices": self.mesh_vertices,
                "merge_threshold": round(self.merge_threshold, 4),
                "rest_prior": round(self.rest_prior, 4), "texture": round(self.texture, 4),
                "limb_plane": round(self.limb_plane, 4),
                "midline_plane": round(self.midline_plane, 4),
                "laplacian": round(self.laplacian, 4),
                "near_by_image": bool(self.near_by_image),
                "lift_hypotheses": bool(self.lift_hypotheses),
                "canonical_frame": self.canonical_frame if self.canonical_frame >= 0 else None}


def draw_native_status(layout, st):
    box = layout.box()
    if st.ok:
        box.label(text=f"Native module {st.version}", icon="CHECKMARK")
        box.label(text="Phases: " + (", ".join(st.phases) if st.phases else "none"))
    else:
        col = box.column(align=True)
        col.alert = True
        col.label(text="Native module unavailable", icon="ERROR")
        for line in wrap(st.message, 44):
            col.label(text=line)
    box.operator("s3o.check_native", icon="FILE_REFRESH")


def wrap(text, width):
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > width:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(cur)
    return lines


class S3OPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    cache_dir: StringProperty(
        name="Cache Folder", subtype="DIR_PATH",
        description="Where phase results are kept; empty keeps them in s3o_cache beside the .blend")

    def draw(self, context):
        layout = self.layout
        draw_native_status(layout, native.status())
        layout.prop(self, "cache_dir")


def preferences(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None
