"""S3O: one video of an animal or a person in, a rigged and animated model out.

ui (panel, preferences) / operators / core (bundle, space, rig, footage, export, phases, jobs,
cache, native). The native module is optional at registration: without it the add-on still
registers, says why in its panel and preferences, and builds rigs from existing bundles.
"""
bl_info = {
    "name": "S3O Rig From Video",
    "author": "S3O developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > S3O",
    "description": "Reconstruct a rigged, animated mesh and its camera from one video and masks",
    "category": "Animation",
}

import atexit  # noqa: E402

import bpy  # noqa: E402
from bpy.props import FloatProperty, PointerProperty  # noqa: E402

from . import native, operators, props, ui  # noqa: E402

_classes = (props.S3OSceneSettings, props.S3OPreferences) + operators.classes + ui.classes


def _stop_jobs():
    """At exit and unregister: a native worker must not outlive the interpreter."""
    operators.STATE.cancel_and_wait(5.0)


def register():
    native.status(refresh=True)  # never raises: a missing module is reported, not fatal
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.s3o = PointerProperty(type=props.S3OSceneSettings)
    bpy.types.WindowManager.s3o_progress = FloatProperty(
        name="Progress", subtype="PERCENTAGE", min=0.0, max=100.0, precision=0,
        options={"SKIP_SAVE"})
    atexit.register(_stop_jobs)


def unregister():
    _stop_jobs()
    atexit.unregister(_stop_jobs)
    del bpy.types.WindowManager.s3o_progress
    del bpy.types.Scene.s3o
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
    operators.STATE.__init__()
    native.forget()
