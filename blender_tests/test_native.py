"""The add-on with the real native module, inside Blender.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_native.py

Needs the built module (build/python/s3o_native*.so, the copy in addon/, or $S3O_NATIVE_SO);
skips with a message when there is none. Checks: it loads and matches this Python; a bundle
written by the native writer reads with the add-on's numpy reader and the other way round;
preprocessing a small synthetic clip through the job object reports advancing progress, is
cached (by the add-on and by the native side); a cancel stops the worker at once; bad input
comes back as one sentence; the operator's headless path runs it.
"""
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402


def body(c):
    so = common.native_so()
    if so is None:
        common.skip("test_native", "no built s3o_native module (run scripts/setup)")
    s3o = common.install_addon(native=so)
    st = s3o.native.status()
    c.check(st.ok, f"native module loads: {st.message}")
    if not st.ok:
        return
    mod = st.module
    running = f"{sys.version_info.major}.{sys.version_info.minor}"
    c.check(mod.PYTHON_VERSION == running, f"built for {mod.PYTHON_VERSION}, Blender runs {running}")
    c.check(os.path.dirname(mod.__file__) == os.path.dirname(s3o.__file__),
            "the module inside the add-on package is the one loaded")
    c.check("preprocess" in st.phases, f"phases offered: {st.phases}")
    print(f"s3o_native {mod.__version__}: phases {st.phases}")
    tmp = common.tmpdir("s3o-native-")

    # Bundles: the native writer and the add-on's numpy reader agree, both ways.
    arrays = common.bundle_arrays(frames=5, chain=2, legs=1)
    ours = common.write_bundle(os.path.join(tmp, "ours"), arrays)
    if hasattr(mod, "read_bundle"):
        d = mod.read_bundle(ours)
        c.check(np.array_equal(np.asarray(d["bone_transforms"]), arrays["bone_transforms"]),
                "native read_bundle reads a numpy-written bundle")
        if hasattr(mod, "write_bundle"):
            theirs = os.path.join(tmp, "theirs")
            mod.write_bundle(theirs, d)
            b = s3o.bundle.read_bundle(theirs)
            c.check(b.bone_count == 3 and b.frame_count == 5 and
                    np.allclose(b.transforms, arrays["bone_transforms"]),
                    "the add-on reads a natively written bundle")

    # Preprocessing a small clip through the job object.
    fdir, mdir = common.make_clip(os.path.join(tmp, "clip"), frames=12, size=(160, 120))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(tmp, "shot.blend"))
    s = bpy.context.scene.s3o
    s.footage, s.masks, s.working_size, s.threads = fdir, mdir, 160, 1
    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    job.start()
    seen = []
    t0 = time.monotonic()
    while not job.finished and time.monotonic() - t0 < 30:
        seen.append(job.snapshot()["fraction"])
        time.sleep(0.005)
    job.wait(5)
    snap = job.snapshot()
    seen.append(snap["fraction"])
    c.check(snap["state"] == "done", f"preprocess done: {snap['state']} {snap['error']}")
    c.check(snap["updates"] >= 2, f"native progress arrived ({snap['updates']} calls)")
    c.check(all(b >= a for a, b in zip(seen, seen[1:])) and seen[-1] == 1.0,
            "progress advances to 100%")
    res = job.results.get("preprocess", {})
    c.check(res.get("frames") == 12 and res.get("from_cache") is False,
            f"preprocess result: {dict((k, res.get(k)) for k in ('frames', 'from_cache'))}")
    print(f"preprocess of 12 frames 160x120: {snap['seconds']:.2f} s, {snap['updates']} progress calls")

    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    job.run()
    c.check(job.from_cache == ["preprocess"], "the add-on finds the finished phase again")
    shutil.rmtree(os.path.join(tmp, "s3o_cache", "runs"))
    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    job.run()
    res = job.results.get("preprocess", {})
    c.check(job.state == "done" and res.get("from_cache") is True,
            f"without the add-on's record the native cache answers: {res.get('from_cache')}")

    # Cancel: a longer clip, cancelled at the first progress report.
    fdir2, mdir2 = common.make_clip(os.path.join(tmp, "long"), frames=150, size=(320, 240))
    s.footage, s.masks, s.working_size = fdir2, mdir2, 320
    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    job.start()
    t0 = time.monotonic()
    while job.snapshot()["updates"] < 1 and not job.finished and time.monotonic() - t0 < 30:
        time.sleep(0.002)
    t_cancel = time.monotonic()
    job.cancel()
    ended = job.wait(60)  # uncancelled, the clip would be preprocessed and end "done"
    dt = time.monotonic() - t_cancel
    snap = job.snapshot()
    c.check(ended and not job.alive, "the worker ends after cancel")
    c.check(snap["state"] == "cancelled", f"state after cancel: {snap['state']} {snap['error']}")
    c.check(job.steps[0].cached() is None, "a cancelled phase is not recorded as done")
    print(f"cancel: worker ended {dt:.3f} s after cancel()")

    # Bad input: fewer masks than frames.
    os.remove(os.path.join(mdir, sorted(os.listdir(mdir))[-1]))
    s.footage, s.masks, s.working_size = fdir, mdir, 160
    job, _ = s3o.operators.make_job(bpy.context, "preprocess")
    job.run()
    snap = job.snapshot()
    c.check(snap["state"] == "failed" and snap["error_kind"] == "input" and "\n" not in snap["error"],
            f"fewer masks than frames: {snap['error_kind']}: {snap['error']!r}")

    # The operator's headless path.
    fdir3, mdir3 = common.make_clip(os.path.join(tmp, "op"), frames=6, size=(96, 72))
    s.footage, s.masks = fdir3, mdir3
    r = bpy.ops.s3o.run_phase(phase="preprocess")
    c.check(r == {"FINISHED"} and "preprocess done" in s3o.operators.STATE.last,
            f"run_phase preprocess: {r} {s3o.operators.STATE.last}")
    common.rmtree(tmp)


common.run_test("test_native", body)
