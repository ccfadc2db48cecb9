"""The phase machinery through its job object, with a pure-Python stand-in for s3o_native.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_jobs.py

(test_native.py does the same against the real module.) Checks: progress advances and ends at
100%; the settings reach the phases under the names their signatures give; results are cached
beside the .blend and found again after a restart; changing t_o reruns only the fine phase;
cancel stops the worker at once and records nothing; errors come back as one sentence of the
right kind; the operator's headless path runs and builds the rig.
"""
import glob
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402


def watch(job, timeout=20.0):
    """Poll a started job like the modal operator's timer does; returns the fractions seen."""
    seen = []
    t0 = time.monotonic()
    while not job.finished and time.monotonic() - t0 < timeout:
        seen.append(job.snapshot()["fraction"])
        time.sleep(0.01)
    job.wait(5.0)
    seen.append(job.snapshot()["fraction"])
    return seen


def body(c):
    tmp = common.tmpdir("s3o-jobs-")
    os.environ["S3O_FAKE_BUNDLE"] = common.make_bundle(os.path.join(tmp, "src"), frames=8,
                                                       chain=2, legs=1)
    os.environ["S3O_FAKE_STEPS"], os.environ["S3O_FAKE_DELAY"] = "10", "0.01"
    fdir, mdir = common.make_clip(os.path.join(tmp, "clip"), frames=8)
    s3o = common.install_addon(native="none", extra_files={"s3o_native.py": common.fake_native()})
    fake = sys.modules["s3o.s3o_native"]
    ctx = bpy.context
    blend = os.path.join(tmp, "shot.blend")
    s = ctx.scene.s3o
    s.footage, s.masks, s.merge_threshold, s.mesh_vertices = fdir, mdir, 0.95, 1500
    s.rest_prior = 4.0
    c.check((s.texture, s.limb_plane, s.midline_plane, s.laplacian, s.near_by_image) == (10.0, 15.0, 0.0, 8.0, False),
            "texture, limb plane, midline plane (off), Laplacian and near legs by image (off) default to the library's")
    s.texture, s.limb_plane, s.midline_plane, s.laplacian, s.near_by_image = 5.0, 0.0, 7.5, 1.0, True
    c.check(s.lift_hypotheses is True, "both lifts are tried by default, as the library does")
    s.lift_hypotheses = False
    c.check(s.subject_size == 55, "the subject size defaults to the library's (FootageOptions)")
    s.subject_size = 40
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    cache_root = os.path.join(tmp, "s3o_cache")
    c.check(s3o.operators.cache_root(ctx) == cache_root, "the cache sits beside the .blend")

    # 1. Progress advances through three phases and ends at 100%.
    job, bundle_dir = s3o.operators.make_job(ctx, "all")
    c.check([st.name for st in job.steps] == ["preprocess", "coarse", "fine"], "all = 3 phases")
    job.start()
    seen = watch(job)
    snap = job.snapshot()
    c.check(snap["state"] == "done", f"job done: {snap}")
    c.check(all(b >= a for a, b in zip(seen, seen[1:])), "progress never goes back")
    c.check(len(set(round(f, 3) for f in seen)) >= 5, f"progress advances in steps: {sorted(set(seen))}")
    c.check(abs(seen[-1] - 1.0) < 1e-9, "progress ends at 100%")
    c.check(snap["updates"] == 30, f"every progress call arrived ({snap['updates']} of 30)")
    c.check(not job.alive, "the worker thread has ended")
    calls = {name: kw for name, kw in fake.CALLS}
    c.check(calls["preprocess"]["subject_size"] == 40 and calls["fine"]["subject_size"] == 40,
            f"the subject size reaches the preprocessing and the phases: {calls}")
    c.check(calls["coarse"]["mesh_vertices"] == 1500 and
            abs(calls["fine"]["merge_threshold"] - 0.95) < 1e-6 and calls["fine"]["rest_prior"] == 4.0,
            f"mesh resolution, t_o and the rest prior reach the phases (taken as **kwargs): {calls}")
    c.check(calls["fine"]["texture"] == 5.0 and calls["fine"]["limb_plane"] == 0.0 and
            calls["fine"]["midline_plane"] == 7.5 and calls["fine"]["laplacian"] == 1.0,
            f"the texture weight, the limb and midline planes and the Laplacian reach the fine phase: {calls['fine']}")
    c.check(calls["coarse"]["near_by_image"] is True and calls["fine"]["near_by_image"] is True,
            f"near legs by image reaches the coarse phase and the fine one (which makes the coarse "
            f"model again when the native cache lacks it): {calls['coarse']} {calls['fine']}")
    c.check(calls["fine"]["lift_hypotheses"] is False,
            f"both lifts turned off reaches the fine phase: {calls['fine']}")
    c.check(s.canonical_frame == -1 and calls["coarse"]["canonical_frame"] is None and
            calls["fine"]["canonical_frame"] is None,
            f"the canonical frame is left to the library by default: {calls['coarse']} {calls['fine']}")
    c.check(s3o.phases.canonical_note(job.results["fine"]) == "Lifted frame 3 (side views 2, 3, 4).",
            f"the fine phase's summary names the lifted frame: {job.results['fine']}")
    c.check(calls["preprocess"]["cache"] == os.path.join(cache_root, "native"),
            "the native cache is inside the cache folder")
    c.check(calls["fine"]["out"] == bundle_dir and os.path.exists(
        os.path.join(bundle_dir, "reconstruction.json")), "the fine phase wrote the bundle")
    c.check(len(glob.glob(os.path.join(cache_root, "runs", "*", "s3o_done.json"))) == 3,
            "three finished phases recorded")

    # 1b. Reports of the phases a step runs first (the native fine phase reports its coarse
    # model reused, or made for the other lift) do not move the bar; the step's own do.
    def nested(progress, cancel):
        progress("preprocess", 1.0, "reused")
        progress("coarse", 1.0, "coarse model ready")
        shown.append((nested_job.snapshot()["phase"], nested_job.snapshot()["message"]))
        snaps.append(nested_job.snapshot()["fraction"])
        progress("fine", 0.5, "half way")
        snaps.append(nested_job.snapshot()["fraction"])
        return {}
    shown = []
    snaps = []
    nested_job = s3o.jobs.Job([s3o.jobs.Step("coarse", lambda progress, cancel: {}),
                               s3o.jobs.Step("fine", nested)])
    nested_job.run()
    c.check(nested_job.state == "done" and snaps == [0.5, 0.75],
            f"only the step's own phase moves the bar (0.5 at the fine step's start, 0.75 half way): {snaps}")
    c.check(shown == [("coarse", "coarse model ready")],
            f"a report that does not move the bar still says what is happening: {shown}")

    # 2. After a restart (module reloaded, file reopened) nothing is redone.
    common.forget_addon()
    bpy.ops.wm.open_mainfile(filepath=blend)
    s3o = common.install_addon(native="none", extra_files={"s3o_native.py": common.fake_native()})
    fake = sys.modules["s3o.s3o_native"]
    job, again_dir = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check(job.state == "done" and job.from_cache == ["preprocess", "coarse", "fine"] and
            not fake.CALLS, f"all three phases from the cache: {job.from_cache} {fake.CALLS}")
    c.check(again_dir == bundle_dir, "the same bundle folder is found again")

    # 3. A new t_o reruns the fine phase only.
    bpy.context.scene.s3o.merge_threshold = 0.9
    job, new_dir = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check([n for n, _ in fake.CALLS] == ["fine"] and new_dir != bundle_dir,
            f"only the fine phase reran: {fake.CALLS}")

    # 3b. So does a new rest prior.
    bpy.context.scene.s3o.rest_prior = 0.0
    fake.CALLS.clear()
    job, _ = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check([n for n, _ in fake.CALLS] == ["fine"], f"only the fine phase reran: {fake.CALLS}")

    # 3c. And a new texture weight, limb plane, midline plane, Laplacian or both lifts.
    for prop, value in (("texture", 0.0), ("limb_plane", 15.0), ("midline_plane", 0.0), ("laplacian", 8.0),
                        ("lift_hypotheses", True)):
        setattr(bpy.context.scene.s3o, prop, value)
        fake.CALLS.clear()
        job, _ = s3o.operators.make_job(bpy.context, "all")
        job.run()
        c.check([n for n, _ in fake.CALLS] == ["fine"], f"a new {prop}: only the fine phase reran: {fake.CALLS}")

    # 3d. Near legs by image is a coarse setting: coarse and fine (which starts from coarse's
    # result) rerun, the preprocessing is kept.
    bpy.context.scene.s3o.near_by_image = False
    fake.CALLS.clear()
    job, _ = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check([n for n, _ in fake.CALLS] == ["coarse", "fine"] and job.from_cache == ["preprocess"],
            f"a new near legs by image: coarse and fine reran, not preprocess: {fake.CALLS} {job.from_cache}")
    c.check(all(kw.get("near_by_image") is False for _, kw in fake.CALLS),
            f"turned off, it reaches both phases as False: {fake.CALLS}")

    # 3e. So is a canonical frame chosen by hand; set back to automatic, the first runs count.
    bpy.context.scene.s3o.canonical_frame = 4
    fake.CALLS.clear()
    job, _ = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check([n for n, _ in fake.CALLS] == ["coarse", "fine"] and job.from_cache == ["preprocess"] and
            all(kw.get("canonical_frame") == 4 for _, kw in fake.CALLS),
            f"canonical frame 4: coarse and fine reran with it: {fake.CALLS} {job.from_cache}")
    c.check(s3o.phases.canonical_note(job.results["coarse"]) == "Lifted frame 4 (side views 2, 3, 4).",
            f"the coarse phase's summary names it: {job.results['coarse']}")
    c.check(s3o.phases.canonical_note({"bundle": "b"}) == "" and s3o.phases.canonical_note(None) == "",
            "a summary that names no lifted frame says nothing")
    bpy.context.scene.s3o.canonical_frame = -1
    fake.CALLS.clear()
    job, _ = s3o.operators.make_job(bpy.context, "all")
    job.run()
    c.check(fake.CALLS == [] and sorted(job.from_cache) == ["coarse", "fine", "preprocess"],
            f"back to automatic: every phase from the cache: {fake.CALLS} {job.from_cache}")

    # 4. Cancel stops the worker within a moment and records nothing.
    os.environ["S3O_FAKE_STEPS"], os.environ["S3O_FAKE_DELAY"] = "400", "0.02"
    bpy.context.scene.s3o.mesh_vertices = 999  # a setting not run yet
    job, _ = s3o.operators.make_job(bpy.context, "coarse")
    job.start()
    t0 = time.monotonic()
    while job.snapshot()["updates"] < 3 and time.monotonic() - t0 < 10:
        time.sleep(0.01)
    c.check(job.snapshot()["updates"] >= 3, "the long job reports progress")
    t_cancel = time.monotonic()
    job.cancel()
    ended = job.wait(30.0)  # uncancelled, the phase would run 8 s and end "done"
    dt = time.monotonic() - t_cancel
    c.check(ended and not job.alive, "the worker ends after cancel")
    c.check(job.state == "cancelled", f"state cancelled: {job.state}")
    print(f"cancel: the stand-in's worker ended {dt:.3f} s after cancel()")
    c.check(job.snapshot()["fraction"] < 1.0, "a cancelled job is not at 100%")
    c.check(job.steps[-1].cached() is None and not os.path.exists(
        os.path.join(job.steps[-1].kwargs["out"], "s3o_done.json")),
        "a cancelled phase is not recorded as done")
    os.environ["S3O_FAKE_STEPS"], os.environ["S3O_FAKE_DELAY"] = "5", "0.01"

    # A frame folder may be given by any frame in it.
    first = os.path.join(fdir, sorted(os.listdir(fdir))[0])
    bpy.context.scene.s3o.footage = first
    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    c.check(job.steps[0].kwargs["footage"] == fdir, "a frame stands for its folder")
    bpy.context.scene.s3o.footage = fdir

    # 5. Errors: the user's input (one sentence, kind input) and internal ones.
    for fail, kind in (("preprocess:input", "input"), ("preprocess:internal", "internal")):
        os.environ["S3O_FAKE_FAIL"] = fail
        bpy.context.scene.s3o.working_size = 320 if kind == "input" else 321  # not cached
        job, _ = s3o.operators.make_job(bpy.context, "preprocess")
        job.run()
        snap = job.snapshot()
        c.check(snap["state"] == "failed" and snap["error_kind"] == kind and
                snap["error"].endswith(".") and "\n" not in snap["error"],
                f"{fail}: failed as {snap['error_kind']}: {snap['error']!r}")
    os.environ.pop("S3O_FAKE_FAIL")
    bpy.context.scene.s3o.footage = os.path.join(tmp, "missing")
    try:
        s3o.operators.make_job(bpy.context, "preprocess")
        c.check(False, "missing footage is refused")
    except s3o.phases.PlanError as e:
        c.check("does not exist" in str(e), f"missing footage: {e}")
    bpy.context.scene.s3o.footage = fdir

    # 6. The operator without a window runs the job to the end and builds the rig.
    n_rigs = sum(1 for ob in bpy.data.objects if ob.get("s3o_role") == "armature")
    r = bpy.ops.s3o.run_phase(phase="all")
    c.check(r == {"FINISHED"}, f"run_phase finishes headless: {r}")
    c.check("done" in s3o.operators.STATE.last and "Lifted frame" in s3o.operators.STATE.last,
            f"panel line, with the lifted frame: {s3o.operators.STATE.last}")
    c.check(bpy.context.scene.s3o.bundle == s3o.operators.STATE.bundle_dir,
            "the bundle folder is in the panel")
    n_after = sum(1 for ob in bpy.data.objects if ob.get("s3o_role") == "armature")
    c.check(n_after == n_rigs + 1, "a rig was built when the phases were done")
    cube = bpy.data.objects.get("Cube")  # the factory scene's, around the origin
    c.check(cube is None or not cube.visible_get(),
            "a mesh that enclosed the rig (the factory cube) is hidden so the rig shows")
    panel = common.draw_panel(s3o.ui.S3O_PT_phases, bpy.context)
    text = panel.text()
    c.check("all done" in text, f"the panel shows how the run ended: {text!r}")
    c.check(("prop", "near_by_image") in [e[:2] for e in panel.log],
            "the phases panel shows the near-legs-by-image checkbox")
    c.check(("prop", "lift_hypotheses") in [e[:2] for e in panel.log],
            "the phases panel shows the both-lifts checkbox")
    common.forget_addon()
    common.rmtree(tmp)


common.run_test("test_jobs", body)
