"""Blender script: a picture of a rig over its footage, seen through its camera, for docs.

Run by scripts/rig_picture (in a window under Xvfb: screenshots need one):
  xvfb-run -a blender --factory-startup FILE.blend --python scripts/lib/rig_picture.py -- \
      --frame N --out PICTURE.png
"""
import argparse
import os
import sys

import bpy


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="rig_picture")
    p.add_argument("--frame", type=int, default=1)
    p.add_argument("--out", required=True)
    return p.parse_args(argv)


ARGS = parse()


def view3d():
    win = bpy.context.window_manager.windows[0]
    area = max((a for a in win.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width)
    return win, area, next(r for r in area.regions if r.type == "WINDOW")


def steps():
    win, area, region = view3d()
    # Only the 3D view, as large as the window.
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.screen.screen_full_area(use_hide_panels=True)
    yield 0.5
    win, area, region = view3d()
    space = area.spaces.active
    # The rig's own camera, and nothing but the rig in front of the footage (a factory
    # scene's cube would enclose it).
    cameras = [ob for ob in bpy.data.objects if ob.type == "CAMERA"]
    ours = [ob for ob in cameras if ob.get("s3o_role") == "camera"]
    if ours or cameras:
        bpy.context.scene.camera = (ours or cameras)[-1]
    for ob in bpy.context.view_layer.objects:
        if ob.type == "MESH" and not ob.get("s3o_role"):
            ob.hide_set(True)
    space.region_3d.view_perspective = "CAMERA"
    space.overlay.show_bones = True
    space.shading.type = "SOLID"
    bpy.context.scene.frame_set(ARGS.frame)
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.view3d.view_center_camera()
    area.tag_redraw()
    yield 1.5
    os.makedirs(os.path.dirname(os.path.abspath(ARGS.out)), exist_ok=True)
    with bpy.context.temp_override(window=win):
        bpy.ops.screen.screenshot(filepath=ARGS.out)
    print(f"rig_picture: wrote {ARGS.out}")
    bpy.ops.wm.quit_blender()


_gen = steps()


def tick():
    try:
        return next(_gen)
    except StopIteration:
        return None
    except Exception as e:  # noqa: BLE001
        print(f"rig_picture: error: {e}")
        os._exit(1)


bpy.app.timers.register(tick, first_interval=2.0)
