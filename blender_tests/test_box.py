"""Masks from a box (issue 8) in the add-on: the arithmetic of a rectangle dragged over the
camera view and of strokes painted over it, the Mark Subject and Paint Corrections
operators, and phases that make their masks from the box (and strokes) first.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_box.py

With a pure-Python stand-in for s3o_native (common.fake_native), so it checks the add-on's
part: the box reaches the native `masks` call in footage pixels, the phases read the masks it
wrote, a second run finds everything in the cache, and bad boxes are refused with a sentence.
(The drag itself, in a real window, is in test_ui.py.)
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402


def body(c):
    tmp = common.tmpdir("s3o-box-")
    os.environ["S3O_FAKE_BUNDLE"] = common.make_bundle(os.path.join(tmp, "src"), frames=6,
                                                       chain=2, legs=1)
    os.environ["S3O_FAKE_STEPS"], os.environ["S3O_FAKE_DELAY"] = "3", "0.0"
    fdir, _ = common.make_clip(os.path.join(tmp, "clip"), frames=6, size=(160, 120))
    s3o = common.install_addon(native="none", extra_files={"s3o_native.py": common.fake_native()})
    fake = sys.modules["s3o.s3o_native"]
    box = s3o.box

    # 1. Region to footage pixels. A camera frame 320x240 in the region, from (40, 30): the
    #    region's y grows upwards, the footage's downwards.
    rect = box.frame_rect([(360, 270), (360, 30), (40, 30), (40, 270)])
    c.check(rect == (40, 30, 360, 270), f"frame rect from its corners: {rect}")
    u, v = box.region_to_footage((40, 270), rect, (160, 120))
    c.check(abs(u) < 1e-9 and abs(v) < 1e-9, f"the frame's top-left is pixel (0, 0): {(u, v)}")
    u, v = box.region_to_footage((200, 150), rect, (160, 120))
    c.check(abs(u - 80) < 1e-9 and abs(v - 60) < 1e-9, f"its centre is (80, 60): {(u, v)}")
    b = box.drag_to_box((360, 30), (200, 150), rect, (160, 120))
    c.check(all(abs(p - q) < 1e-9 for p, q in zip(b, (80, 60, 160, 120))),
            f"a drag from bottom-right to the centre: {b}")
    b = box.drag_to_box((0, 0), (200, 150), rect, (160, 120))
    c.check(all(abs(p - q) < 1e-9 for p, q in zip(b, (0, 60, 80, 120))),
            f"a drag beyond the frame is clipped to it: {b}")
    back = box.box_to_region((80, 60, 160, 120), rect, (160, 120))
    c.check(all(abs(p - q) < 1e-9 for p, q in zip(back, (200, 30, 360, 150))),
            f"and drawn back where it was dragged: {back}")
    for start, end, why in (((100, 100), (100.5, 200), "a line"),
                            ((0, 0), (20, 20), "outside the frame")):
        try:
            box.drag_to_box(start, end, rect, (160, 120))
            c.check(False, f"a drag over {why} is refused")
        except ValueError as e:
            c.check("covers nothing" in str(e), f"{why}: {e}")
    try:
        box.frame_rect([(0, 0), None, (1, 1), (2, 2)])
        c.check(False, "a frame partly behind the view is refused")
    except ValueError as e:
        c.check("camera" in str(e), f"frame behind the view: {e}")

    # 1b. A stroke painted over the same frame: footage pixels, the brush's radius scaled with
    #     them (the region shows the 160-pixel footage 320 pixels wide), points off the frame
    #     dropped, the same point twice kept once.
    st = box.drag_to_stroke([(40, 270), (200, 150), (200, 150), (500, 150)], rect, (160, 120), 10,
                            frame=3, foreground=False)
    c.check(st == {"frame": 3, "points": [[0.0, 0.0], [80.0, 60.0]], "foreground": False,
                   "radius": 5.0}, f"a stroke in footage pixels: {st}")
    pts, radius = box.stroke_to_region(st, rect, (160, 120))
    c.check(pts == [(40.0, 270.0), (200.0, 150.0)] and radius == 10.0,
            f"and drawn back where it was painted: {pts} {radius}")
    try:
        box.drag_to_stroke([(0, 0), (10, 10)], rect, (160, 120), 10, frame=0)
        c.check(False, "a stroke off the frame is refused")
    except ValueError as e:
        c.check("missed the footage" in str(e), f"a stroke off the frame: {e}")
    c.check(box.stroke_summary([st, dict(st, foreground=True), dict(st, frame=4)]) ==
            "3 strokes on 2 frames: 1 subject, 2 background" and
            box.stroke_summary([]) == "No corrections painted.", "the panel's line on the strokes")

    # 2. The operator stores the box (as a drag ends, or from a script).
    s = bpy.context.scene.s3o
    s.footage = fdir
    bpy.ops.s3o.import_footage()
    r = bpy.ops.s3o.mark_subject(box=(30, 20, 110, 100), frame=2)
    c.check(r == {"FINISHED"} and s.mask_source == "BOX" and tuple(s.box) == (30, 20, 110, 100)
            and s.box_frame == 2, f"Mark Subject stores the box: {r} {tuple(s.box)} {s.box_frame}")
    for bad, why in (((50, 50, 50, 90), "covers nothing"), ((500, 400, 600, 450), "outside")):
        try:
            r = bpy.ops.s3o.mark_subject(box=bad, frame=0)
        except RuntimeError as e:  # an operator's ERROR report reaches a script as this
            r = str(e)
        c.check(why in str(r),
                f"a box that {why} is refused with a sentence: {r}")
        c.check(tuple(s.box) == (30, 20, 110, 100), "and the old box is kept")
    text = common.draw_panel(s3o.ui.S3O_PT_footage, bpy.context)
    c.check("Frame 2: (30, 20) to (110, 100)" in text.text() and
            text.buttons("s3o.mark_subject"), f"the panel shows the box: {text.text()!r}")
    c.check(text.buttons("s3o.paint_corrections") and "No corrections painted." in text.text()
            and not text.buttons("s3o.clear_corrections"),
            f"and offers to paint corrections, none yet: {text.text()!r}")

    # 2b. Paint Corrections adds strokes (as painting ends, or from a script); bad ones are
    #     refused with a sentence and change nothing; Clear Corrections drops them.
    fix = [{"frame": 1, "points": [[40, 50], [60, 50]], "foreground": False, "radius": 4},
           {"frame": 4, "points": [[70, 60]], "foreground": True, "radius": 6}]
    r = bpy.ops.s3o.paint_corrections(strokes=json.dumps(fix))
    c.check(r == {"FINISHED"} and s.strokes_list() == fix, f"the strokes are kept: {s.strokes_list()}")
    for bad, why in (("[{\"frame\": 1}]", "not strokes"),
                     (json.dumps([dict(fix[0], points=[[500, 50]])]), "outside")):
        try:
            r = bpy.ops.s3o.paint_corrections(strokes=bad)
        except RuntimeError as e:
            r = str(e)
        c.check(why in str(r) and s.strokes_list() == fix, f"bad strokes are refused ({why}): {r}")
    text = common.draw_panel(s3o.ui.S3O_PT_footage, bpy.context)
    c.check("2 strokes on 2 frames: 1 subject, 1 background" in text.text() and
            text.buttons("s3o.clear_corrections"), f"the panel counts them: {text.text()!r}")
    bpy.context.scene.frame_set(bpy.context.scene.frame_start + 1)
    bpy.ops.s3o.clear_corrections(all_frames=False)
    c.check(s.strokes_list() == fix[1:], f"clearing this frame keeps the others: {s.strokes_list()}")
    bpy.ops.s3o.clear_corrections()
    c.check(s.strokes_list() == [], "clearing all drops them all")

    # 3. Phases from the box: masks first, then the phases on the masks it wrote.
    blend = os.path.join(tmp, "shot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    job, bundle_dir = s3o.operators.make_job(bpy.context, "all")
    c.check([st.name for st in job.steps] == ["masks", "preprocess", "coarse", "fine"],
            f"masks come first: {[st.name for st in job.steps]}")
    job.run()
    snap = job.snapshot()
    c.check(snap["state"] == "done", f"the job ends: {snap['state']} {snap['error']}")
    calls = dict(fake.CALLS)
    c.check(calls["masks"]["box"] == [30, 20, 110, 100] and calls["masks"]["box_frame"] == 2,
            f"the box reaches the native call in footage pixels: {calls.get('masks')}")
    masks_out = calls["masks"]["out"]
    c.check(len(os.listdir(masks_out)) == 6, "a mask per frame was written")
    c.check(job.steps[1].kwargs["masks"] == masks_out, "the phases read the masks made from the box")
    c.check(all(st.kwargs.get("masks_from_box") is True for st in job.steps[2:]) and
            "masks_from_box" not in job.steps[1].kwargs and calls["fine"]["masks_from_box"] is True,
            "the phases after preprocessing are told the masks were made, so they fit them with "
            f"the made masks' loss: {[st.kwargs.get('masks_from_box') for st in job.steps]}")
    fake.CALLS.clear()
    job2, bundle_dir2 = s3o.operators.make_job(bpy.context, "all")
    job2.run()
    c.check(job2.snapshot()["from_cache"] == ["masks", "preprocess", "coarse", "fine"] and
            not fake.CALLS and bundle_dir2 == bundle_dir,
            f"a second run finds every step in the cache: {job2.snapshot()['from_cache']}")
    c.check(calls["masks"]["strokes"] is None, "without corrections no strokes are passed")
    s.box = (30, 20, 120, 100)
    job3, bundle_dir3 = s3o.operators.make_job(bpy.context, "all")
    c.check(bundle_dir3 != bundle_dir, "another box is another result")
    bpy.ops.s3o.paint_corrections(strokes=json.dumps(fix))
    job4, bundle_dir4 = s3o.operators.make_job(bpy.context, "all")
    c.check(bundle_dir4 != bundle_dir3, "corrections make other masks, so another result")
    fake.CALLS.clear()
    job4.run()
    calls = dict(fake.CALLS)
    c.check(job4.snapshot()["state"] == "done" and calls["masks"]["strokes"] == fix,
            f"the strokes reach the native call: {calls.get('masks')}")
    bpy.ops.s3o.clear_corrections()

    # 3c. Make Masks: the masks alone, then shown in front of the camera view to check them
    #     (the footage stays behind); Show Masks takes them away and brings them back.
    fake.CALLS.clear()
    r = bpy.ops.s3o.run_phase(phase="masks")
    calls = dict(fake.CALLS)
    c.check(r == {"FINISHED"} and list(calls) == ["masks"] and s.made_masks == calls["masks"]["out"]
            and len(os.listdir(s.made_masks)) == 6,
            f"Make Masks makes the masks and nothing else: {r} {list(calls)} {s.made_masks}")
    cam = bpy.context.scene.camera.data
    shown = [b for b in cam.background_images if b.clip is not None and b.clip.name.startswith("S3O masks")]
    behind = [b for b in cam.background_images if b.display_depth == "BACK" and b.clip is not None]
    c.check(len(shown) == 1 and shown[0].display_depth == "FRONT" and abs(shown[0].alpha - 0.5) < 1e-6
            and os.path.dirname(bpy.path.abspath(shown[0].clip.filepath)) == s.made_masks
            and behind and s3o.footage.masks_shown(cam),
            f"and shows them in front of the footage: {[(b.clip.name, b.display_depth) for b in cam.background_images]}")
    text = common.draw_panel(s3o.ui.S3O_PT_footage, bpy.context)
    c.check(text.button_texts("s3o.show_masks") == ["Hide Masks"] and
            text.buttons("s3o.show_masks")[0][1] and
            {"phase": "masks"} in [b[0] for b in text.buttons("s3o.run_phase")],
            f"the panel offers to make them again and to hide them: {text.button_texts('s3o.show_masks')}")
    bpy.ops.s3o.show_masks()
    c.check(not s3o.footage.masks_shown(cam) and behind[0].clip is not None and
            not any(m.name.startswith("S3O masks") for m in bpy.data.movieclips),
            "Show Masks again takes them away, and their clip, and keeps the footage")
    bpy.ops.s3o.show_masks()
    c.check(s3o.footage.masks_shown(cam), "and once more brings them back")
    bpy.ops.s3o.show_masks()
    job5, _ = s3o.operators.make_job(bpy.context, "masks")
    job5.run()
    c.check(job5.snapshot()["from_cache"] == ["masks"], "made masks come from the cache the next time")
    s.mask_source = "FILES"
    s.masks = ""
    try:
        s3o.operators.make_job(bpy.context, "all")
        c.check(False, "without masks or a box nothing runs")
    except s3o.phases.PlanError as e:
        c.check("masks" in str(e) and "box" in str(e), f"no masks and no box: {e}")
    try:
        s3o.operators.make_job(bpy.context, "masks")
        c.check(False, "without a box no masks are made")
    except s3o.phases.PlanError as e:
        c.check("Mark Subject" in str(e), f"Make Masks without a box: {e}")

    # 4. batch.py's --box reaches the same path (argument checks only; test_batch runs clips).
    sys.path.insert(0, os.path.join(common.REPO, "scripts"))
    import batch
    a = batch.parse(["--footage", fdir, "--box", "30,20,110,100", "--box-frame", "2",
                     "--out", os.path.join(tmp, "b.blend")])
    c.check(a.box == (30.0, 20.0, 110.0, 100.0) and a.box_frame == 2, f"--box parsed: {a.box}")
    strokes_file = os.path.join(tmp, "strokes.json")
    with open(strokes_file, "w") as f:
        json.dump({"strokes": fix}, f)
    a = batch.parse(["--footage", fdir, "--box", "30,20,110,100", "--strokes", strokes_file,
                     "--out", os.path.join(tmp, "b.blend")])
    c.check(a.strokes == fix, f"--strokes read: {a.strokes}")
    broken = os.path.join(tmp, "broken.json")
    with open(broken, "w") as f:
        f.write("[{")
    for argv, want in ((["--footage", fdir, "--box", "1,2,3", "--out", "x.blend"], "four numbers"),
                       (["--footage", fdir, "--box", "1,2,3,4", "--masks", fdir, "--out", "x.blend"],
                        "not both"),
                       (["--footage", fdir, "--masks", fdir, "--strokes", strokes_file, "--out",
                         "x.blend"], "give --box too"),
                       (["--footage", fdir, "--box", "1,2,3,4", "--strokes", broken, "--out",
                         "x.blend"], "not JSON"),
                       (["--footage", fdir, "--box", "1,2,3,4", "--strokes", broken + "x", "--out",
                         "x.blend"], "cannot be read")):
        try:
            batch.parse(argv)
            c.check(False, f"{argv} is refused")
        except batch.BatchError as e:
            c.check(want in str(e), f"{' '.join(argv[2:4])}: {e}")
    common.forget_addon()
    common.rmtree(tmp)


common.run_test("test_box", body)
