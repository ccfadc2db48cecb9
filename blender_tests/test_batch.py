"""scripts/batch.py: one clip, a folder with one bad clip, bad arguments.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_batch.py

Each case runs `blender -b --factory-startup --python scripts/batch.py -- ...` in a subprocess:
- a small clip with a bundle: exit 0, the .blend holds the rig (bones, a key per frame, the
  footage behind the camera), the .glb and .fbx exist; the same clip without a bundle runs the
  phases when this build has them, and otherwise says in one sentence that it lacks them (1);
- a folder of three clips, one broken: the other two convert, exit 2 naming the broken one; run
  again, the converted ones are skipped and the broken one still fails;
- bad arguments: exit 2 with one sentence each.
"""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402

BATCH = os.path.join(common.REPO, "scripts", "batch.py")


def batch(*args, timeout=120):
    cmd = ["blender", "-b", "--factory-startup", "--python", BATCH, "--"] + list(args)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("batch: error:")]
    said = [ln for ln in r.stdout.splitlines() if ln.startswith("batch:")]
    return r.returncode, errors, said, r


def one_sentence(lines):
    return len(lines) == 1 and lines[0].rstrip().endswith(".") and \
        lines[0].count(". ") <= 1


def body(c):
    tmp = common.tmpdir("s3o-batch-")
    T = 10
    bundle = common.make_bundle(os.path.join(tmp, "bundle"), frames=T, chain=2, legs=1)
    fdir, mdir = common.make_clip(os.path.join(tmp, "clip"), frames=T, size=(320, 240))
    out = os.path.join(tmp, "out")

    # 1. A small clip, built from its bundle, with both exports.
    rc, errors, said, r = batch("--footage", fdir, "--masks", mdir, "--bundle", bundle,
                                "--out", os.path.join(out, "a.blend"), "--glb",
                                os.path.join(out, "a.glb"), "--fbx", os.path.join(out, "a.fbx"))
    c.check(rc == 0 and not errors, f"one clip converts: rc {rc} {errors} {r.stderr[-1500:]}")
    for ext in ("blend", "glb", "fbx"):
        p = os.path.join(out, "a." + ext)
        c.check(os.path.exists(p) and os.path.getsize(p) > 0, f"a.{ext} written")
    c.check(not [f for f in os.listdir(out) if "partial" in f], "no partial files left")
    if os.path.exists(os.path.join(out, "a.blend")):
        bpy.ops.wm.open_mainfile(filepath=os.path.join(out, "a.blend"))
        arms = [ob for ob in bpy.data.objects if ob.get("s3o_role") == "armature"]
        cams = [ob for ob in bpy.data.objects if ob.get("s3o_role") == "camera"]
        c.check(len(arms) == 1 and len(arms[0].data.bones) == 3, "the .blend holds one 3-bone rig")
        if arms:
            act = arms[0].animation_data.action
            lens = {len(fc.keyframe_points) for fc in act.fcurves}
            c.check(lens == {T}, f"a key on each of the {T} frames: {lens}")
            names = json.loads(arms[0].data["s3o_bones"])
            c.check(names == ["root", "spine_1", "leg_0"], f"bones {names}")
        c.check(len(cams) == 1 and len(cams[0].data.background_images) == 1 and
                cams[0].data.background_images[0].clip is not None and
                cams[0].data.background_images[0].clip.frame_duration == T,
                "the footage is behind the camera")
        scene = bpy.context.scene
        c.check(scene.frame_start == 1 and scene.frame_end == T, "the scene spans the clip")
        bpy.ops.wm.read_homefile(use_empty=True)

    # The same clip without a bundle: the phases, or one sentence saying they are missing.
    sys.path.insert(0, os.path.join(common.REPO, "build", "python"))
    so = common.native_so()
    has_phases = False
    if so:
        r0 = subprocess.run(["blender", "-b", "--factory-startup", "--python-expr",
                             f"import sys; sys.path.insert(0, {os.path.dirname(so)!r}); "
                             "import s3o_native as n; print('PHASES', all(hasattr(n, p) for p in "
                             "('preprocess', 'coarse', 'fine')))"], capture_output=True, text=True)
        has_phases = "PHASES True" in r0.stdout
    rc, errors, said, r = batch("--footage", fdir, "--masks", mdir, "--working-size", "160", "--subject-size", "0",
                                "--merge-threshold", "0.9", "--rest-prior", "1", "--texture", "5", "--limb-plane", "0",
                                "--midline-plane", "7.5", "--laplacian", "3", "--near-legs-by-image",
                                "--no-lift-hypotheses", "--out", os.path.join(out, "phases.blend"), timeout=600)
    if has_phases:
        c.check(rc == 0 and os.path.exists(os.path.join(out, "phases.blend")),
                f"the phases run on a small clip: rc {rc} {errors}")
        import glob
        metas = [json.load(open(p)) for p in
                 glob.glob(os.path.join(out, "s3o_cache", "**", "reconstruction.json"), recursive=True)]
        fine = [m["settings"] for m in metas if "fine_s" in m.get("phases", {})]
        c.check(len(fine) == 1 and fine[0].get("merge_threshold") == 0.9 and
                fine[0].get("rest_prior") == 1 and fine[0].get("working_size") == 160 and
                fine[0].get("subject_size") == 0 and
                fine[0].get("texture") == 5 and fine[0].get("limb_plane") == 0 and
                fine[0].get("midline_plane") == 7.5 and fine[0].get("laplacian") == 3 and
                fine[0].get("lift_hypotheses") is False,
                f"the settings reach the native fine phase: {fine}")
        # a coarse setting: the coarse bundle records it, and the fine one (made from coarse's)
        c.check(len(metas) >= 2 and all(m["settings"].get("near_legs_by_image") is True for m in metas),
                f"near legs by image reaches the native coarse and fine phases: "
                f"{[(m.get('phases'), m['settings'].get('near_legs_by_image')) for m in metas]}")
        progress = [ln for ln in said if "%" in ln]
        c.check(len(progress) >= 2, f"progress lines printed: {progress[:5]}")
    else:
        c.check(rc == 1 and one_sentence(errors) and "phase" in errors[0],
                f"without the phases in this build: rc {rc}, {errors}")
        print("note: this s3o_native build has no coarse/fine phases; batch said so:", errors)

    # 2. A folder with one bad clip.
    folder = os.path.join(tmp, "clips")
    for name in ("alpha", "bravo", "charlie"):
        d = os.path.join(folder, name)
        common.make_clip(d, frames=T, size=(160, 120))
        common.make_bundle(os.path.join(d, "bundle"), frames=T, chain=2, legs=1)
    os.remove(os.path.join(folder, "bravo", "bundle", "faces.npy"))
    out2 = os.path.join(tmp, "converted")
    rc, errors, said, r = batch("--folder", folder, "--out-dir", out2, "--glb")
    c.check(rc == 2, f"a bad clip makes the run fail with 2: rc {rc}")
    c.check(len(errors) == 1 and "bravo" in errors[0] and "faces.npy" in errors[0],
            f"the error names the clip and the problem: {errors}")
    for name in ("alpha", "charlie"):
        c.check(all(os.path.exists(os.path.join(out2, name + ext)) for ext in (".blend", ".glb")),
                f"{name} converted despite bravo")
    c.check(not os.path.exists(os.path.join(out2, "bravo.blend")), "nothing written for bravo")
    c.check(any("2 converted, 0 skipped, 1 failed" in ln for ln in said), f"summary: {said[-1:]}")
    rc, errors, said, r = batch("--folder", folder, "--out-dir", out2, "--glb")
    skipped = [ln for ln in said if "skipped" in ln and ln.endswith("skipped")]
    c.check(rc == 2 and len(skipped) == 2 and "bravo" in " ".join(errors),
            f"second run skips alpha and charlie, fails bravo again: rc {rc} {skipped} {errors}")

    # 3. Bad arguments: exit 2, one sentence each.
    bad = [
        [],
        ["--out", os.path.join(tmp, "x.blend")],
        ["--footage", os.path.join(tmp, "nope.mp4"), "--masks", mdir, "--out",
         os.path.join(tmp, "x.blend")],
        ["--footage", fdir, "--masks", mdir, "--out", os.path.join(tmp, "x.txt")],
        ["--bundle", os.path.join(tmp, "clip"), "--out", os.path.join(tmp, "x.blend")],
        ["--folder", os.path.join(tmp, "none"), "--out-dir", out2],
        ["--folder", folder],
        ["--no-such-option"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--glb", "x.obj"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--rest-prior", "-1"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--limb-plane", "-1"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--midline-plane", "-1"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--laplacian", "-1"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--subject-size", "-1"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--texture", "2000"],
        ["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--canonical-frame", "-2"],
        ["--folder", folder, "--out-dir", out2, "--canonical-frame", "3"],  # a frame of one clip
    ]
    # Two through Blender (the exit code must survive it), the rest in this process (same code,
    # without a Blender start each).
    for args in bad[:1] + bad[2:3]:
        rc, errors, said, r = batch(*args)
        c.check(rc == 2 and one_sentence(errors), f"bad arguments {args}: rc {rc}, {errors}")
    import importlib.util
    import io
    import contextlib
    spec = importlib.util.spec_from_file_location("s3o_batch", BATCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for args in bad:
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = mod.main(args)
        errors = [ln for ln in err.getvalue().splitlines() if ln.startswith("batch: error:")]
        c.check(rc == 2 and one_sentence(errors), f"bad arguments {args}: rc {rc}, {errors}")
    c.check(not os.path.exists(os.path.join(tmp, "x.blend")), "no output from bad arguments")
    # The defaults repeat the library's (tests/native/test_cli.py pins the same numbers).
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend")])
    c.check((a.merge_threshold, a.texture, a.limb_plane, a.midline_plane, a.laplacian) == (0.99, 10.0, 15.0, 0.0, 8.0),
            f"t_o, texture, limb plane, midline plane (off) and Laplacian default to the library's: {a}")
    c.check(a.subject_size == 55 and mod.settings(a).get("subject_size") == 55,
            f"the subject size defaults to the library's (FootageOptions): {mod.settings(a)}")
    c.check(a.near_by_image is False and mod.settings(a).get("near_by_image") is False,
            f"near legs by image is off by default, as the library's: {mod.settings(a)}")
    c.check(mod.settings(a).get("lift_hypotheses") is True,
            f"both lifts are tried by default, as the library does: {mod.settings(a)}")
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--no-lift-hypotheses"])
    c.check(mod.settings(a).get("lift_hypotheses") is False,
            f"--no-lift-hypotheses reaches the phases: {mod.settings(a)}")
    # and reach the phases' settings (checked here too, for builds without the phases)
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--midline-plane", "7.5"])
    c.check(mod.settings(a).get("midline_plane") == 7.5, f"the midline plane reaches the phases: {mod.settings(a)}")
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--laplacian", "1"])
    c.check(mod.settings(a).get("laplacian") == 1, f"the Laplacian reaches the phases: {mod.settings(a)}")
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--near-legs-by-image"])
    c.check(mod.settings(a).get("near_by_image") is True,
            f"near legs by image reaches the phases: {mod.settings(a)}")
    c.check(mod.settings(mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend")]))
            .get("canonical_frame") is None, "the canonical frame is the library's choice by default")
    a = mod.parse(["--bundle", bundle, "--out", os.path.join(tmp, "x.blend"), "--canonical-frame", "5"])
    c.check(mod.settings(a).get("canonical_frame") == 5, f"a canonical frame reaches the phases: {mod.settings(a)}")
    common.rmtree(tmp)


common.run_test("test_batch", body)
