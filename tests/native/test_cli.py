"""The s3o command line: subcommands, help, exit codes, clear errors, the cache."""
import json
import os
import shutil
import subprocess

import cv2
import numpy as np
import pytest

from conftest import box_around, write_clip


def run(cli, *args):
    return subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=300)


def test_help_on_every_subcommand(cli):
    top = run(cli, "--help")
    assert top.returncode == 0 and "preprocess" in top.stdout and "info" in top.stdout
    for sub in ["preprocess", "coarse", "fine", "reconstruct", "info"]:
        r = run(cli, sub, "--help")
        assert r.returncode == 0 and "Usage" in r.stdout, sub


def test_unknown_subcommand_and_missing_arguments_are_exit_2(cli):
    assert run(cli, "bogus").returncode == 2
    assert run(cli, "preprocess", "--footage", "x").returncode == 2


def test_preprocess_writes_cache_and_report_then_reuses(cli, clip, tmp_path):
    frames, masks = clip
    args = ["preprocess", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--working-size", 80, "--subject-size", 0, "--json"]
    first = run(cli, *args, "--out", tmp_path / "report")
    assert first.returncode == 0, first.stderr
    summary = json.loads(first.stdout)
    assert summary["frames"] == 5 and summary["from_cache"] is False
    assert (tmp_path / "report" / "preprocess.json").exists()
    assert any((tmp_path / "report" / "debug").glob("flow_*.png"))
    # plain progress lines when not on a terminal
    assert "preprocess 100%" in first.stderr
    second = run(cli, *args)
    assert second.returncode == 0 and json.loads(second.stdout)["from_cache"] is True
    info = run(cli, "info", summary["cache_entry"], "--json")
    assert info.returncode == 0 and json.loads(info.stdout)["working_size"] == [80, 48]


def expect_clear_error(r, needle):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [l for l in r.stderr.strip().splitlines() if l.startswith("s3o: error:")]
    assert len(lines) == 1, r.stderr
    assert needle in lines[0], lines[0]


def test_bad_inputs_exit_2_with_one_sentence_and_write_nothing(cli, tmp_path):
    frames, masks = write_clip(tmp_path / "clip", frames=4, size=(96, 64))
    out = tmp_path / "out"
    base = ["preprocess", "--cache", tmp_path / "cache", "--out", out]

    def check(needle, footage=frames, mask_dir=masks):
        expect_clear_error(run(cli, *base, "--footage", footage, "--masks", mask_dir), needle)
        assert not out.exists(), "a failed run must not leave an output folder"
        leftovers = [p for p in tmp_path.iterdir() if p.name.startswith(".out.partial")]
        assert not leftovers

    check("missing.mp4", footage=tmp_path / "missing.mp4")
    (tmp_path / "text.mp4").write_text("not a video")
    check("text.mp4 is not a video", footage=tmp_path / "text.mp4")
    w = cv2.VideoWriter(str(tmp_path / "empty.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10, (96, 64))
    w.release()
    check("empty.avi", footage=tmp_path / "empty.avi")
    spare = tmp_path / "spare.png"
    shutil.move(masks / "00003.png", spare)
    check("3 masks")
    shutil.copy(spare, masks / "00003.png")
    shutil.copy(spare, masks / "00004.png")
    check("5 masks")
    os.remove(masks / "00004.png")
    cv2.imwrite(str(masks / "00001.png"), np.full((32, 32), 255, np.uint8))
    check("00001.png is 32x32")
    cv2.imwrite(str(masks / "00001.png"), np.zeros((64, 96), np.uint8))
    check("frame 1")
    shutil.copy(spare, masks / "00001.png")
    (masks / "notes.txt").write_text("x")
    check("notes.txt")
    os.remove(masks / "notes.txt")
    # an output folder that cannot be written (even root cannot create folders in /proc)
    r = run(cli, "preprocess", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", "/proc/s3o-cannot-write")
    expect_clear_error(r, "/proc/s3o-cannot-write")
    # an output folder holding a user's files is never replaced
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.txt").write_text("precious")
    r = run(cli, "preprocess", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", mine)
    expect_clear_error(r, "did not write")
    assert (mine / "thesis.txt").read_text() == "precious"
    # a bad setting names the setting
    r = run(cli, "preprocess", "--footage", frames, "--masks", masks, "--flow", "raft")
    expect_clear_error(r, "flow method")


def test_dog_preprocess_caches_and_second_run_reuses(cli, davis, tmp_path):
    dog = davis("dog")
    args = ["preprocess", "--footage", dog / "frames", "--masks", dog / "masks", "--cache",
            tmp_path / "cache", "--json", "--threads", 2]
    first = run(cli, *args)
    assert first.returncode == 0, first.stderr
    s = json.loads(first.stdout)
    assert s["frames"] == 60 and s["working_size"] == [480, 270] and not s["from_cache"]
    assert s["flow_reliable_on_subject"] > 0.8
    second = json.loads(run(cli, *args).stdout)
    assert second["from_cache"] and second["cache_entry"] == s["cache_entry"]


def check_bundle(bundle):
    from conftest import SHARED
    checker = SHARED / "tools" / "check_bundle.py"
    if not checker.exists():
        pytest.skip(f"{checker} is absent")
    r = subprocess.run(["/usr/bin/python3", str(checker), str(bundle), "--strict-kinematic"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
    return r.stdout


def test_coarse_on_dog_writes_a_bundle_and_reuses_the_cache(cli, davis, tmp_path):
    dog = davis("dog")
    args = ["coarse", "--footage", dog / "frames", "--masks", dog / "masks", "--cache",
            tmp_path / "cache", "--out", tmp_path / "bundle", "--json", "--threads", 2]
    first = run(cli, *args)
    assert first.returncode == 0, first.stderr
    s = json.loads(first.stdout)
    assert s["endpoints"] == 6 and s["bones"] >= 6
    assert s["canonical_iou"] >= 0.85
    # the side views it was chosen among, each one that --canonical-frame could lift instead
    assert s["canonical_frame"] in s["canonical_candidates"] and len(s["canonical_candidates"]) >= 2
    assert all(0 <= f < 60 for f in s["canonical_candidates"])
    assert "coarse 100%" in first.stderr
    check_bundle(tmp_path / "bundle")
    meta = json.loads((tmp_path / "bundle" / "reconstruction.json").read_text())
    assert meta["canonical_frame"] == s["canonical_frame"]
    assert meta["settings"]["threads"] == 2 and "coarse_s" in meta["phases"]
    assert (tmp_path / "bundle" / "debug" / "skeleton2d.png").exists()
    assert (tmp_path / "bundle" / "debug" / "coarse_overlay.png").exists()
    posed = np.load(tmp_path / "bundle" / "posed_vertices.npy")
    second = json.loads(run(cli, *args).stdout)
    assert second["from_cache"] and second["canonical_frame"] == s["canonical_frame"]
    # the cached model rewrites the same bundle
    assert np.array_equal(np.load(tmp_path / "bundle" / "posed_vertices.npy"), posed)
    # and a fresh run of the same build and settings computes the same model
    fresh = run(cli, *args, "--fresh")
    assert fresh.returncode == 0 and not json.loads(fresh.stdout)["from_cache"]
    assert np.array_equal(np.load(tmp_path / "bundle" / "posed_vertices.npy"), posed)
    # another side view chosen by hand is lifted, and the side views are still named
    other = next(f for f in s["canonical_candidates"] if f != s["canonical_frame"])
    hand = run(cli, *args, "--canonical-frame", other)
    assert hand.returncode == 0, hand.stderr
    hand = json.loads(hand.stdout)
    assert hand["canonical_frame"] == other and hand["canonical_candidates"] == s["canonical_candidates"]
    assert "chosen by the user" in hand["canonical_reason"]


def test_coarse_on_a_blob_still_gives_a_valid_bundle(cli, clip, tmp_path):
    frames, masks = clip
    r = run(cli, "coarse", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", tmp_path / "b", "--json")
    assert r.returncode == 0, r.stderr
    check_bundle(tmp_path / "b")


def test_coarse_near_legs_by_image_is_a_setting_of_the_bundle_and_the_cache(cli, clip, tmp_path):
    frames, masks = clip
    for flag, value in (([], False), (["--near-legs-by-image"], True)):
        out = tmp_path / ("near" if value else "found")
        r = run(cli, "coarse", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
                "--out", out, *flag)
        assert r.returncode == 0, r.stderr
        assert json.loads((out / "reconstruction.json").read_text())["settings"]["near_legs_by_image"] is value
    # two settings, two cache entries: the second run did not reuse the first's coarse model
    assert len(list((tmp_path / "cache").rglob("coarse.json"))) == 2


def test_coarse_bad_setting_is_exit_2(cli, clip, tmp_path):
    frames, masks = clip
    r = run(cli, "coarse", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", tmp_path / "b", "--canonical-frame", 99)
    expect_clear_error(r, "99")
    assert not (tmp_path / "b").exists()


def evaluate(bundle, data):
    from conftest import ROOT
    r = subprocess.run([str(ROOT / "scripts" / "evaluate"), str(bundle), str(data), "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_reconstruct_on_dog_follows_the_subject(cli, davis, tmp_path):
    """All phases on DAVIS dog: a valid rig bundle that covers the masks and moves with the
    keypoints far better than no motion (12.9), with the debug pictures of every phase."""
    dog = davis("dog")
    r = run(cli, "reconstruct", "--footage", dog / "frames", "--masks", dog / "masks", "--cache",
            tmp_path / "cache", "--out", tmp_path / "bundle", "--json", "--threads", 2)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert {"preprocess_s", "coarse_s", "fine_s"} <= set(s["phases"])
    assert s["mean_iou"] > 0.8
    stages = {st["stage"]: st for st in s["stages"]}
    assert {"start", "tracked", "epoch 4"} <= set(stages) and s["stages"][-1]["stage"] == "epoch 4"
    assert stages["epoch 4"]["mean_iou"] > stages["start"]["mean_iou"]  # the fit follows the dog
    check_bundle(tmp_path / "bundle")
    debug = {p.name for p in (tmp_path / "bundle" / "debug").iterdir()}
    assert {"skeleton2d.png", "coarse_overlay.png"} <= debug
    assert any(n.startswith("fine_") for n in debug)
    assert any(n.startswith("skeleton_bones_") for n in debug)
    scores = evaluate(tmp_path / "bundle", dog)
    assert scores["mIoU"] > 0.8
    assert scores["PCK-T"] > 40
    # The learned rig's leaves end at the tips of their parts: the mean of the vertices each
    # dominates at or beyond the 0.9 quantile of their distances from its head.
    bundle = tmp_path / "bundle"
    bones = json.loads((bundle / "reconstruction.json").read_text())["bones"]
    V, W = np.load(bundle / "canonical_vertices.npy"), np.load(bundle / "skin_weights.npy")
    parents = {b["parent"] for b in bones}
    leaves = [i for i in range(len(bones)) if i not in parents]
    assert leaves
    for i in leaves:
        part = V[W.argmax(1) == i]
        if len(part) < 4:
            continue
        d = np.linalg.norm(part - bones[i]["head"], axis=1)
        tip = part[d >= np.sort(d)[int(0.9 * (len(d) - 1))]].mean(0)
        assert np.linalg.norm(tip - bones[i]["tail"]) < 1e-3 * np.ptp(V, axis=0).max(), bones[i]["name"]


def test_fine_from_a_box_fits_with_the_box_masks_loss(cli, clip, tmp_path):
    """With --box the masks are made, cached and fitted with the loss meant for made masks
    (cauchy 8 in every fit), and the bundle says so."""
    frames, masks = clip
    first = cv2.imread(str(sorted(masks.iterdir())[0]), cv2.IMREAD_GRAYSCALE)
    box = ",".join(f"{v:g}" for v in box_around(first))
    r = run(cli, "fine", "--footage", frames, "--box", box, "--box-frame", 0, "--cache", tmp_path / "cache",
            "--out", tmp_path / "b", "--json", "--epochs", 1)
    assert r.returncode == 0, r.stderr
    settings = json.loads((tmp_path / "b" / "reconstruction.json").read_text())["settings"]
    assert settings["masks_from_box"] is True and settings["silhouette_loss"] == "cauchy 8"
    assert json.loads(r.stdout)["stages"][-1]["mean_iou"] > 0.5
    check_bundle(tmp_path / "b")


def test_fine_on_a_small_clip_and_cancel_leaves_nothing(cli, clip, tmp_path):
    frames, masks = clip
    r = run(cli, "fine", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", tmp_path / "b", "--json", "--epochs", 1, "--rest-prior", 2)
    assert r.returncode == 0, r.stderr
    check_bundle(tmp_path / "b")
    meta = json.loads((tmp_path / "b" / "reconstruction.json").read_text())
    assert meta["settings"]["rest_prior"] == 2 and meta["settings"]["epochs"] == 1
    # given masks keep the fits' own silhouette loss
    assert meta["settings"]["masks_from_box"] is False and meta["settings"]["silhouette_loss"] == "huber 8"
    # the fit's IoU at each stage, for people to see where a clip is won or lost
    summary = json.loads(r.stdout)
    stages = summary["stages"]
    assert [st["stage"] for st in stages] == ["start", "tracked", "epoch 1"]
    # one epoch: no M-step, so nothing settled; the alternation's count is in the summary
    assert summary["epochs_run"] == 1 and summary["skeleton_settled_after"] == 0
    assert all(0 <= st["mean_iou"] <= 1 and 0 <= st["canonical_iou"] <= 1 for st in stages)
    assert stages[-1]["mean_iou"] > 0.5
    # a negative prior is refused by name before any work, and nothing is written
    r = run(cli, "fine", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", tmp_path / "neg", "--rest-prior", -1)
    expect_clear_error(r, "rest_prior")
    assert not (tmp_path / "neg").exists()
    # the texture term and the limb-plane prior are on by default, can be turned off, and a
    # negative weight is named. The defaults are the library's, which the add-on's panel and
    # scripts/batch.py repeat (their tests pin the same numbers): t_o 0.99, texture 10, limb
    # plane 15, midline plane 0, Laplacian 8.
    assert meta["settings"]["texture"] == 10 and meta["settings"]["limb_plane"] == 15
    assert meta["settings"]["laplacian"] == 8
    assert meta["settings"]["merge_threshold"] == 0.99
    assert meta["settings"]["midline_plane"] == 0    # off by default, and set by its flag below
    r = run(cli, "fine", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
            "--out", tmp_path / "plain", "--epochs", 1, "--texture", 0, "--limb-plane", 0, "--midline-plane", 15,
            "--laplacian", 1, "--no-lift-hypotheses")
    assert r.returncode == 0, r.stderr
    plain = json.loads((tmp_path / "plain" / "reconstruction.json").read_text())["settings"]
    assert plain["texture"] == 0 and plain["limb_plane"] == 0 and plain["midline_plane"] == 15
    assert plain["laplacian"] == 1
    # both lifts are tried unless --no-lift-hypotheses; the summary lists the lifts fitted
    assert meta["settings"]["lift_hypotheses"] is True and plain["lift_hypotheses"] is False
    assert [lift["kept"] for lift in summary["lifts"]] == [True]
    for flag, name in (("--texture", "texture"), ("--limb-plane", "limb_plane"), ("--midline-plane", "midline_plane"),
                       ("--laplacian", "laplacian")):
        r = run(cli, "fine", "--footage", frames, "--masks", masks, "--cache", tmp_path / "cache",
                "--out", tmp_path / "neg", flag, -1)
        expect_clear_error(r, name)
        assert not (tmp_path / "neg").exists()
    # Ctrl-C during the fine phase: exit 130, no bundle replaced or half-written
    import signal
    import time
    proc = subprocess.Popen([cli, "fine", "--footage", str(frames), "--masks", str(masks), "--cache",
                             str(tmp_path / "cache2"), "--out", str(tmp_path / "c")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "cancelled" in err
    assert not (tmp_path / "c").exists()
    assert not [p for p in tmp_path.iterdir() if ".partial" in p.name]


def test_masks_with_strokes_and_bad_stroke_files(cli, clip, tmp_path):
    """s3o masks --strokes FILE: a background stroke across the disc clears it on its frame;
    a stroke file that is missing, not JSON or wrong is exit 2 naming it, and nothing is
    written."""
    frames, masks = clip
    truth3 = cv2.imread(str(masks / "00003.png"), 0)
    ys, xs = np.nonzero(truth3)
    cx, cy = int(round(xs.mean())), int(round(ys.mean()))
    strokes = tmp_path / "strokes.json"
    strokes.write_text(json.dumps({"strokes": [
        {"frame": 3, "points": [[cx - 40, cy], [cx + 40, cy]], "foreground": False, "radius": 3}]}))
    box = ",".join(str(v) for v in box_around(cv2.imread(str(masks / "00002.png"), 0)))
    out = tmp_path / "masks"
    r = run(cli, "masks", "--footage", frames, "--box", box, "--box-frame", 2, "--strokes", strokes,
            "--out", out, "--threads", 2, "--quiet")
    assert r.returncode == 0, r.stderr
    made = cv2.imread(str(out / "00003.png"), 0)
    assert made[cy - 2:cy + 3, cx - 20:cx + 21].max() == 0
    assert made[cy - 10, cx] > 0  # the disc above the stroke stays

    for text, needle in (("[{\"frame\": 3,", "not JSON"), ("[{\"frame\": 3}]", "points"),
                         ("[{\"frame\": 30, \"points\": [[1, 2]]}]", "frame 30")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        r = run(cli, "masks", "--footage", frames, "--box", box, "--strokes", bad,
                "--out", tmp_path / "none", "--quiet")
        assert r.returncode == 2 and needle in r.stderr, r.stderr
        assert not (tmp_path / "none").exists()
    r = run(cli, "masks", "--footage", frames, "--box", box, "--strokes", tmp_path / "missing.json",
            "--out", tmp_path / "none", "--quiet")
    assert r.returncode == 2 and "missing.json" in r.stderr, r.stderr
    # on a phase, strokes need the box they correct
    r = run(cli, "coarse", "--footage", frames, "--masks", masks, "--strokes", strokes,
            "--out", tmp_path / "b")
    assert r.returncode == 2 and "--box" in r.stderr, r.stderr
