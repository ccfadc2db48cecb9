"""The add-on in a real Blender window under Xvfb: the modal run, Esc, undo, and screenshots.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_ui.py
(re-runs itself as `xvfb-run -a blender --factory-startup --enable-event-simulate --python ...`;
skips when xvfb-run is missing). In the window:
- the S3O tab of the sidebar opens (by clicking its tab) and the panel draws;
- Run Phase runs modally: progress advances in the panel's bar while the interface keeps
  drawing; an Esc pressed in the window cancels the worker; a second run finishes;
- Build Rig is one undo step: undo removes the rig, redo brings it back;
- Mark Subject turns a drag into the box, and Paint Corrections a Ctrl-drag into a background
  stroke and, after an arrow key, a click into a subject dot on the next frame, all in
  footage pixels;
- screenshots of the panel (during and after a run) and of the rig over the footage are saved
  in blender_tests/output/ for a person to look at (panel_running.png, panel.png, rig.png,
  window.png).
Uses the real native module when built, else the test's pure-Python stand-in.
"""
import os
import subprocess
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402

NAME = "test_ui"
SIZE = (1600, 1000)


def relaunch():
    if not subprocess.run(["sh", "-c", "command -v xvfb-run"], capture_output=True).stdout:
        common.skip(NAME, "xvfb-run is not installed (Debian package xvfb)")
    env = dict(os.environ, S3O_UI_CHILD="1")
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {SIZE[0]}x{SIZE[1]}x24", "blender",
           "--factory-startup", "--enable-event-simulate", "--python", os.path.abspath(__file__)]
    try:
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired as e:
        print((e.stdout or b"")[-4000:] if isinstance(e.stdout, bytes) else (e.stdout or "")[-4000:])
        print(f"{NAME}: the windowed Blender did not finish in 240 s")
        os._exit(1)
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith(("FAIL", "ui:", NAME, "SKIP"))]
    print("\n".join(lines))
    if r.returncode != 0:
        print(r.stdout[-3000:], r.stderr[-3000:])
    sys.stdout.flush()
    os._exit(r.returncode)


if bpy.app.background:
    relaunch()

# --- in the window -------------------------------------------------------------------------------
bpy.context.preferences.view.show_splash = False
checks = common.Checks(NAME)
c = checks
drawn = {"main": 0, "phases_progress": []}


def fail_out():
    traceback.print_exc()
    checks.failures.append("crashed")
    try:
        common.forget_addon()
    finally:
        checks.finish()


try:
    so = common.native_so()
    if so:
        s3o = common.install_addon(native=so)
    else:
        s3o = common.install_addon(native="none", extra_files={"s3o_native.py": common.fake_native()})
        os.environ["S3O_FAKE_STEPS"], os.environ["S3O_FAKE_DELAY"] = "100", "0.02"
    print(f"ui: native module {'built' if so else 'stand-in'}: {s3o.native.status().message}")
    tmp = common.tmpdir("s3o-ui-")
    long_f, long_m = common.make_clip(os.path.join(tmp, "long"), frames=80, size=(320, 240))
    clip_f, clip_m = common.make_clip(os.path.join(tmp, "dog"), frames=24, size=(320, 240))
    bundle = common.make_bundle(os.path.join(tmp, "bundle"), frames=24, chain=3, legs=2,
                                image_size=(320, 240))
    os.environ["S3O_FAKE_BUNDLE"] = bundle
    os.makedirs(common.OUTPUT, exist_ok=True)
    # Note when our panel draws (it only does when its tab is showing).
    _draw = s3o.ui.S3O_PT_main.draw
    _draw_phases = s3o.ui.S3O_PT_phases.draw

    def draw_main(self, context):
        drawn["main"] += 1
        _draw(self, context)

    def draw_phases(self, context):
        job = s3o.operators.STATE.job
        if job is not None and not job.finished:
            drawn["phases_progress"].append(context.window_manager.s3o_progress)
        _draw_phases(self, context)
    s3o.ui.S3O_PT_main.draw = draw_main
    s3o.ui.S3O_PT_phases.draw = draw_phases
except Exception:  # noqa: BLE001
    fail_out()


def view3d():
    win = bpy.context.window_manager.windows[0]
    area = max((a for a in win.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width)
    region = next(r for r in area.regions if r.type == "WINDOW")
    ui = next(r for r in area.regions if r.type == "UI")
    return win, area, region, ui


def override():
    win, area, region, _ = view3d()
    return bpy.context.temp_override(window=win, area=area, region=region)


def rigs():
    return sum(1 for ob in bpy.data.objects if ob.get("s3o_role") == "armature")


def screenshot(path):
    win = view3d()[0]
    with bpy.context.temp_override(window=win):
        bpy.ops.screen.screenshot(filepath=path)
    return path


def crop_panel(full, out):
    import cv2
    img = cv2.imread(full)
    ui = view3d()[3]
    if img is None:
        return None
    h = img.shape[0]
    panel = img[h - (ui.y + ui.height):h - ui.y, ui.x:ui.x + ui.width]
    cv2.imwrite(out, panel)
    return panel


def scenario():
    win, area, region, ui = view3d()
    space = area.spaces.active
    space.show_region_ui = True
    area.tag_redraw()
    yield 0.5
    # Open the S3O tab: click down the sidebar's tab strip until our panel draws.
    win, area, region, ui = view3d()
    x = ui.x + ui.width - 9
    for dy in range(20, ui.height - 20, 12):
        before = drawn["main"]
        y = ui.y + ui.height - dy
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
        area.tag_redraw()
        yield 0.15
        drawn_before = drawn["main"]
        area.tag_redraw()
        yield 0.1
        if drawn["main"] > drawn_before > before:
            break
    c.check(drawn["main"] > 0, "the S3O tab opens and the panel draws")
    # Park the mouse over the 3D view so Esc goes to the window, not a text field.
    win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=region.x + 200, y=region.y + 200)

    # Saved, so the cache goes beside the .blend in the test's folder, not the user's cache.
    with override():
        bpy.ops.wm.save_as_mainfile(filepath=os.path.join(tmp, "shot.blend"))
    s = bpy.context.scene.s3o
    s.footage, s.masks, s.working_size, s.threads = long_f, long_m, 320, 1
    # 1. A modal run cancelled by Esc.
    with override():
        r = bpy.ops.s3o.run_phase("INVOKE_DEFAULT", phase="preprocess")
    c.check(r == {"RUNNING_MODAL"}, f"Run Phase goes modal in a window: {r}")
    job = s3o.operators.STATE.job
    t0 = time.monotonic()
    while job.snapshot()["updates"] < 2 and not job.finished and time.monotonic() - t0 < 20:
        yield 0.05
    t_esc = time.monotonic()
    win.event_simulate(type="ESC", value="PRESS", x=region.x + 200, y=region.y + 200)
    win.event_simulate(type="ESC", value="RELEASE", x=region.x + 200, y=region.y + 200)
    t_token = None
    while not job.finished and time.monotonic() - t_esc < 10:
        if t_token is None and job.token.cancelled:
            t_token = time.monotonic()
        yield 0.02
    t_token = t_token or time.monotonic()
    dt = time.monotonic() - t_esc
    print(f"ui: Esc reached the operator after {t_token - t_esc:.3f} s; the worker stopped "
          f"{time.monotonic() - t_token:.3f} s later")
    c.check(job.state == "cancelled", f"Esc cancels the run: {job.state} {job.error}")
    yield 0.5
    c.check(not s3o.operators.STATE.running and "cancelled" in s3o.operators.STATE.last,
            f"the operator ended and says so: {s3o.operators.STATE.last!r}")
    print(f"ui: Esc stopped the worker in {dt:.3f} s")

    # 2. A modal run to the end, watched through the panel.
    drawn["phases_progress"].clear()
    s.footage, s.masks, s.working_size = long_f, long_m, 320  # the cancelled run cached nothing
    with override():
        r = bpy.ops.s3o.run_phase("INVOKE_DEFAULT", phase="preprocess")
    job = s3o.operators.STATE.job
    t0 = time.monotonic()
    shot_running = False
    while not job.finished and time.monotonic() - t0 < 60:
        view3d()[1].tag_redraw()
        if not shot_running and 10 < bpy.context.window_manager.s3o_progress < 80:
            shot_running = True
            crop_panel(screenshot(os.path.join(tmp, "running.png")),
                       os.path.join(common.OUTPUT, "panel_running.png"))
        yield 0.05
    yield 0.6
    seen = drawn["phases_progress"]
    c.check(job.state == "done", f"the second run finishes: {job.state} {job.error}")
    c.check(len(seen) >= 2 and any(0 < p < 100 for p in seen),
            f"the panel redrew with progress while it ran: {seen[:10]}")
    c.check("preprocess done" in s3o.operators.STATE.last, f"panel line: {s3o.operators.STATE.last}")
    print(f"ui: the panel drew {len(seen)} times during a {job.seconds:.2f} s run")

    # 3. The footage and the rig, with undo. The factory scene's cube would enclose the rig.
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob)
    s.footage, s.masks = clip_f, clip_m
    # Operators called from Python push an undo step only when asked (the second argument), as
    # a click on their button always does.
    with override():
        bpy.ops.s3o.import_footage("EXEC_DEFAULT", True)
    n0 = rigs()
    with override():
        r = bpy.ops.s3o.build_rig("INVOKE_DEFAULT", True, bundle=bundle)
    c.check(r == {"FINISHED"} and rigs() == n0 + 1, "Build Rig adds one rig")
    s.bundle = bundle
    yield 0.3
    with override():
        bpy.ops.ed.undo()
    yield 0.3
    c.check(rigs() == n0, f"undo removes the rig ({rigs()} rigs, {n0} before)")
    with override():
        bpy.ops.ed.redo()
    yield 0.3
    c.check(rigs() == n0 + 1, "redo brings the rig back")

    # 4. Screenshots for a person: the panel, and the rig over the footage through its camera.
    win, area, region, ui = view3d()
    area.spaces.active.region_3d.view_perspective = "CAMERA"
    area.spaces.active.overlay.show_bones = True
    bpy.context.scene.frame_set(12)
    with override():
        bpy.ops.view3d.view_center_camera()
    area.tag_redraw()
    yield 1.0
    full = screenshot(os.path.join(common.OUTPUT, "window.png"))
    import cv2
    img = cv2.imread(full)
    c.check(img is not None and img.shape[0] > 100, "a screenshot of the window was saved")
    if img is not None:
        h = img.shape[0]
        panel = img[h - (ui.y + ui.height):h - ui.y, ui.x:ui.x + ui.width]
        view = img[h - (area.y + area.height):h - area.y, area.x:area.x + area.width]
        cv2.imwrite(os.path.join(common.OUTPUT, "panel.png"), panel)
        cv2.imwrite(os.path.join(common.OUTPUT, "rig.png"), view)
        c.check(panel.size and float(panel.std()) > 5, "the panel screenshot is not blank")
        print(f"ui: screenshots in {common.OUTPUT}: window.png, panel.png, rig.png"
              f"{', panel_running.png' if os.path.exists(os.path.join(common.OUTPUT, 'panel_running.png')) else ''}")

    # 5. Mark Subject: a rectangle dragged over the camera view becomes a box in footage pixels.
    win, area, region, ui = view3d()
    rv3d = area.spaces.active.region_3d
    rect = s3o.operators.camera_frame_rect(bpy.context, region, rv3d)
    size = s3o.operators.footage_size(bpy.context)
    want = (0.2 * size[0], 0.3 * size[1], 0.7 * size[0], 0.8 * size[1])
    xa, ya, xb, yb = s3o.box.box_to_region(want, rect, size)  # region: (x0, bottom, x1, top)
    bpy.context.scene.frame_set(5)
    area.tag_redraw()
    yield 0.3
    with override():
        r = bpy.ops.s3o.mark_subject("INVOKE_DEFAULT")
    c.check(r == {"RUNNING_MODAL"}, f"Mark Subject waits for a drag in the camera view: {r}")
    yield 0.2
    path = [(xa, yb), ((xa + xb) / 2, (ya + yb) / 2), (xb, ya)]  # top-left to bottom-right
    wx, wy = region.x + round(path[0][0]), region.y + round(path[0][1])
    win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=wx, y=wy)
    win.event_simulate(type="LEFTMOUSE", value="PRESS", x=wx, y=wy)
    for px, py in path[1:]:
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=region.x + round(px),
                           y=region.y + round(py))
        yield 0.1
    wx, wy = region.x + round(path[-1][0]), region.y + round(path[-1][1])
    win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=wx, y=wy)
    for _ in range(20):  # the events are handled on the next turns of the event loop
        yield 0.1
        if bpy.context.scene.s3o.mask_source == "BOX":
            break
    s = bpy.context.scene.s3o  # afresh: undo and redo above replaced the scene's data
    got = tuple(s.box)
    px = size[0] / max(rect[2] - rect[0], 1)  # footage pixels per region pixel
    c.check(s.mask_source == "BOX" and all(abs(g - w) <= 1.5 * px for g, w in zip(got, want)),
            f"the dragged rectangle is the box in footage pixels: {got} (wanted {want})")
    c.check(s.box_frame == 5 - bpy.context.scene.frame_start,
            f"on the frame showing: {s.box_frame}")

    # 6. Paint Corrections: a Ctrl-drag over the camera view is a background stroke in footage
    #    pixels on the frame showing, with the brush's radius in footage pixels; Enter keeps it.
    s.set_strokes([])
    s.stroke_radius = 8.0
    want = [(0.3 * size[0], 0.5 * size[1]), (0.45 * size[0], 0.55 * size[1]), (0.6 * size[0], 0.5 * size[1])]
    left, bottom, right, top = rect
    path = [(left + u * (right - left) / size[0], top - v * (top - bottom) / size[1]) for u, v in want]
    with override():
        r = bpy.ops.s3o.paint_corrections("INVOKE_DEFAULT")
    c.check(r == {"RUNNING_MODAL"}, f"Paint Corrections waits for strokes in the camera view: {r}")
    yield 0.2
    points = [(region.x + round(px), region.y + round(py)) for px, py in path]
    win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=points[0][0], y=points[0][1], ctrl=True)
    win.event_simulate(type="LEFTMOUSE", value="PRESS", x=points[0][0], y=points[0][1], ctrl=True)
    for wx, wy in points[1:]:
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=wx, y=wy, ctrl=True)
        yield 0.1
    win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=points[-1][0], y=points[-1][1], ctrl=True)
    yield 0.1
    # The next frame (the arrow key reaches the frame change while painting), and a subject
    # dot there.
    win.event_simulate(type="RIGHT_ARROW", value="PRESS", x=points[-1][0], y=points[-1][1])
    win.event_simulate(type="RIGHT_ARROW", value="RELEASE", x=points[-1][0], y=points[-1][1])
    yield 0.2
    win.event_simulate(type="LEFTMOUSE", value="PRESS", x=points[1][0], y=points[1][1])
    win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=points[1][0], y=points[1][1])
    yield 0.1
    win.event_simulate(type="RET", value="PRESS", x=points[-1][0], y=points[-1][1])
    win.event_simulate(type="RET", value="RELEASE", x=points[-1][0], y=points[-1][1])
    for _ in range(20):
        yield 0.1
        if bpy.context.scene.s3o.strokes_list():
            break
    s = bpy.context.scene.s3o
    strokes = s.strokes_list()
    ok = len(strokes) == 2
    st = strokes[0] if ok else {}
    ends = (st.get("points") or [[0, 0]])[0], (st.get("points") or [[0, 0]])[-1]
    c.check(ok and st["foreground"] is False and st["frame"] == 5 - bpy.context.scene.frame_start
            and all(abs(g - w) <= 1.5 * px for e, t in zip(ends, (want[0], want[-1])) for g, w in zip(e, t))
            and abs(st["radius"] - 8.0) < 0.05,
            f"the Ctrl-drag is a background stroke in footage pixels: {strokes} (wanted {want[0]} to "
            f"{want[-1]}, radius 8)")
    dot = strokes[1] if ok else {}
    c.check(ok and dot["foreground"] is True and dot["frame"] == st["frame"] + 1 and
            len(dot["points"]) == 1 and
            all(abs(g - w) <= 1.5 * px for g, w in zip(dot["points"][0], want[1])),
            f"and a click on the next frame, after the arrow key, a subject dot there: {strokes}")
    common.rmtree(tmp)


_gen = None


def tick():
    global _gen
    try:
        if _gen is None:
            _gen = scenario()
        return next(_gen)
    except StopIteration:
        common.forget_addon()
        checks.finish()
    except Exception:  # noqa: BLE001
        fail_out()
    return None


def watchdog():
    print(f"{NAME}: the scenario did not finish in 180 s")
    checks.failures.append("timeout")
    common.forget_addon()
    checks.finish()


bpy.app.timers.register(tick, first_interval=1.5)
bpy.app.timers.register(watchdog, first_interval=180.0)
