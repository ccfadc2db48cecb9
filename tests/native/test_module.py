"""The pybind11 module: preprocessing, progress and cancel from Python threads, bundles."""
import json
import subprocess
import threading

import cv2
import numpy as np
import pytest

from conftest import SHARED, box_around, write_clip


def test_module_reports_its_python(native):
    import sys
    assert native.PYTHON_VERSION == f"{sys.version_info.major}.{sys.version_info.minor}"
    assert native.__version__


def test_preprocess_returns_arrays_and_reuses_the_cache(native, tmp_path):
    frames, masks = write_clip(tmp_path / "clip", frames=5, size=(320, 192), speed=4)
    calls = []
    r = native.preprocess(str(frames), str(masks), cache=str(tmp_path / "cache"), working_size=160,
                          subject_size=0, progress=lambda p, f, m: calls.append((p, f, m)), arrays=True)
    assert r["frames"] == 5 and not r["from_cache"]
    assert r["working_size"] == [160, 96] and r["original_size"] == [320, 192]
    assert r["images"].shape == (5, 96, 160, 3) and r["images"].dtype == np.uint8
    assert r["masks"].shape == (5, 96, 160) and set(np.unique(r["masks"])) == {0, 255}
    assert r["flow_forward"].shape == (4, 96, 160, 2) and r["flow_forward"].dtype == np.float32
    # The disc moves 4 px per frame at 320 wide: 2 px at 160 wide, to the right.
    inside = r["masks"][1] > 0
    assert abs(np.median(r["flow_forward"][1][inside][:, 0]) - 2.0) < 0.3
    assert abs(np.median(r["flow_forward"][1][inside][:, 1])) < 0.3
    assert calls and calls[-1][1] == 1.0 and all(c[0] == "preprocess" for c in calls)
    again = native.preprocess(str(frames), str(masks), cache=str(tmp_path / "cache"), working_size=160,
                              subject_size=0)
    assert again["from_cache"] and again["cache_entry"] == r["cache_entry"]
    # The disc is under 55 pixels across at 160 wide, so by default the resolution rises.
    raised = native.preprocess(str(frames), str(masks), cache=str(tmp_path / "cache"), working_size=160)
    assert 160 < raised["working_size"][0] <= 320 and not raised["from_cache"]
    # the summary gives the subject's size in its smaller frames: under 55 as asked, 55 raised
    sizes = sorted(np.sqrt((r["masks"] > 0).sum(axis=(1, 2))))
    assert r["subject_pixels"] == pytest.approx(sizes[0], abs=0.01) and r["subject_pixels"] < 55
    assert raised["subject_pixels"] == pytest.approx(55, abs=1.5)


def test_cancel_from_another_thread_stops_the_work(native, tmp_path):
    frames, masks = write_clip(tmp_path / "long", frames=40, size=(320, 192))
    token = native.CancelToken()
    seen = []

    def progress(phase, fraction, message):
        seen.append(fraction)

    result = {}

    def work():
        try:
            native.preprocess(str(frames), str(masks), cache=str(tmp_path / "cache"), working_size=0,
                              flow="farneback", progress=progress, cancel=token)
            result["ok"] = True
        except native.Cancelled:
            result["cancelled"] = True

    worker = threading.Thread(target=work)
    worker.start()
    # The GIL is released during the native work: this thread keeps running and cancels.
    while not seen and worker.is_alive():
        worker.join(0.01)
    token.cancel()
    worker.join(30)
    assert not worker.is_alive()
    assert result == {"cancelled": True}
    assert not any((tmp_path / "cache").glob("preprocess-*"))


def test_exception_in_progress_callback_propagates(native, clip, tmp_path):
    frames, masks = clip

    def bad(phase, fraction, message):
        raise RuntimeError("callback failed")

    with pytest.raises(RuntimeError, match="callback failed"):
        native.preprocess(str(frames), str(masks), cache=str(tmp_path / "c"), progress=bad)


def test_bad_input_is_an_input_error_naming_the_file(native, clip, tmp_path):
    frames, masks = clip
    with pytest.raises(native.InputError, match="nothing.mp4"):
        native.preprocess(str(tmp_path / "nothing.mp4"), str(masks))
    with pytest.raises(native.InputError, match="flow method"):
        native.preprocess(str(frames), str(masks), flow="raft")
    assert issubclass(native.InputError, native.Error)
    assert issubclass(native.Cancelled, native.Error)


def small_bundle(frames=3):
    """Two bones in a chain, the child bending about its head; LBS-exact."""
    x = np.linspace(0, 2, 11, dtype=np.float32)
    V = np.stack([np.repeat(x, 2), np.tile([-0.1, 0.1], 11), np.zeros(22)], 1).astype(np.float32)
    faces = np.array([[2 * i, 2 * i + 1, 2 * i + 3] for i in range(10)] +
                     [[2 * i, 2 * i + 3, 2 * i + 2] for i in range(10)], np.int32)
    w = 1 / (1 + np.exp(-10 * (V[:, 0] - 1)))
    W = np.stack([1 - w, w], 1).astype(np.float32)
    G = np.zeros((frames, 2, 4, 4), np.float32)
    for t in range(frames):
        root = np.eye(4)
        root[:3, 3] = [0, 0, 4 + t]
        a = 0.3 * t
        bend = np.eye(4)
        bend[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        bend[:3, 3] = np.array([1, 0, 0]) - bend[:3, :3] @ np.array([1, 0, 0])
        G[t, 0], G[t, 1] = root, root @ bend
    Xh = np.concatenate([V, np.ones((22, 1), np.float32)], 1)
    P = np.einsum("nb,tbij,nj->tni", W, G, Xh)[..., :3].astype(np.float32)
    K = np.repeat(np.array([[[200, 0, 160], [0, 200, 120], [0, 0, 1]]], np.float32), frames, 0)
    meta = {"image_size": [320, 240], "fps": 24.0, "frames": [f"{t:05d}.jpg" for t in range(frames)],
            "bones": [{"name": "root", "parent": -1, "head": [0, 0, 0], "tail": [1, 0, 0]},
                      {"name": "tip", "parent": 0, "head": [1, 0, 0], "tail": [2, 0, 0]}],
            "phases": {}, "settings": {"made_by": "test"}, "canonical_frame": 1}
    return {"meta": meta, "canonical_vertices": V, "faces": faces, "skin_weights": W,
            "bone_transforms": G, "posed_vertices": P, "intrinsics": K}


def test_bundle_round_trip_and_shared_checker(native, tmp_path):
    b = small_bundle()
    native.write_bundle(str(tmp_path / "b"), b)
    r = native.read_bundle(str(tmp_path / "b"))
    for k in ["canonical_vertices", "faces", "skin_weights", "bone_transforms", "posed_vertices",
              "intrinsics"]:
        np.testing.assert_allclose(r[k], b[k], atol=1e-6)
    assert r["meta"]["canonical_frame"] == 1 and r["meta"]["settings"] == {"made_by": "test"}
    # numpy alone reads what the native writer wrote
    assert np.load(tmp_path / "b" / "posed_vertices.npy").dtype == np.float32
    meta = json.loads((tmp_path / "b" / "reconstruction.json").read_text())
    assert meta["format"] == "s3o-bundle" and meta["version"] == 1
    checker = SHARED / "tools" / "check_bundle.py"
    if not checker.exists():
        pytest.skip(f"{checker} is absent")
    out = subprocess.run(["/usr/bin/python3", str(checker), str(tmp_path / "b"), "--strict-kinematic"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout
    assert "bundle ok" in out.stdout


def test_write_bundle_refuses_a_broken_one_and_writes_nothing(native, tmp_path):
    b = small_bundle()
    b["posed_vertices"] = b["posed_vertices"] + 0.5
    with pytest.raises(native.Error, match="linear blend skinning"):
        native.write_bundle(str(tmp_path / "bad"), b)
    assert not (tmp_path / "bad").exists()
    assert list(tmp_path.iterdir()) == []


def _iou(a, b):
    a, b = a > 0, b > 0
    return (a & b).sum() / max((a | b).sum(), 1)


def test_masks_from_a_box_follow_the_subject(native, clip, tmp_path):
    """masks(): a box around the disc on the middle frame gives its mask on every frame."""
    import glob
    frames, masks = clip
    truth = [cv2.imread(p, 0) for p in sorted(glob.glob(str(masks / "*.png")))]
    box = box_around(truth[2])
    seen = []
    out = tmp_path / "masks"
    r = native.masks(str(frames), str(out), box=box, box_frame=2, threads=2,
                     progress=lambda phase, f, msg: seen.append((phase, f)))
    assert r["frames"] == len(truth) and r["box_frame"] == 2 and r["masks"] == str(out)
    made = [cv2.imread(p, 0) for p in sorted(glob.glob(str(out / "*.png")))]
    assert len(made) == len(truth) and made[0].shape == truth[0].shape
    ious = [_iou(m, t) for m, t in zip(made, truth)]
    assert min(ious) > 0.8, ious
    assert seen and seen[-1][1] == pytest.approx(1.0) and all(p == "masks" for p, _ in seen)


def test_a_phase_from_a_box_fits_with_the_box_masks_loss(native, clip, tmp_path):
    """fine(box=...): the masks are made from the box and every fit uses the loss meant for
    made masks; the bundle's settings say so, and given masks keep the fits' own."""
    frames, masks = clip
    box = box_around(cv2.imread(str(sorted(masks.iterdir())[0]), cv2.IMREAD_GRAYSCALE))
    native.fine(str(frames), None, str(tmp_path / "b"), box=box, box_frame=0, epochs=1, threads=2,
                cache=str(tmp_path / "cache"))
    settings = json.loads((tmp_path / "b" / "reconstruction.json").read_text())["settings"]
    assert settings["masks_from_box"] is True and settings["silhouette_loss"] == "cauchy 8"
    native.fine(str(frames), str(masks), str(tmp_path / "g"), epochs=1, threads=2,
                cache=str(tmp_path / "cache"))
    settings = json.loads((tmp_path / "g" / "reconstruction.json").read_text())["settings"]
    assert settings["masks_from_box"] is False and settings["silhouette_loss"] == "huber 8"
    # the joint solve's texture term and limb-plane prior are on by default
    assert settings["texture"] > 0 and settings["limb_plane"] > 0
    assert settings["laplacian"] == 8  # the library's, which the add-on and scripts/batch.py show
    # and t_o is the library's 0.99, as the add-on and scripts/batch.py show it
    assert settings["merge_threshold"] == 0.99
    # the add-on makes the masks with masks() first and says so when it runs the phases
    # (and here the texture term and the limb-plane prior are turned off by keyword)
    native.fine(str(frames), str(masks), str(tmp_path / "m"), epochs=1, threads=2, masks_from_box=True,
                texture=0.0, limb_plane=0.0, midline_plane=15.0, laplacian=1.0, cache=str(tmp_path / "cache"))
    settings = json.loads((tmp_path / "m" / "reconstruction.json").read_text())["settings"]
    assert settings["masks_from_box"] is True and settings["silhouette_loss"] == "cauchy 8"
    assert settings["texture"] == 0 and settings["limb_plane"] == 0 and settings["midline_plane"] == 15
    assert settings["laplacian"] == 1
    # both lifts are tried by default, and lift_hypotheses=False turns that off; the disc has
    # no mirrored legs, so either way one lift is fitted and kept
    assert settings["lift_hypotheses"] is True
    s = native.fine(str(frames), str(masks), str(tmp_path / "o"), epochs=1, threads=2, lift_hypotheses=False,
                    cache=str(tmp_path / "cache"))
    settings = json.loads((tmp_path / "o" / "reconstruction.json").read_text())["settings"]
    assert settings["lift_hypotheses"] is False
    assert [lift["kept"] for lift in s["lifts"]] == [True] and s["agreement"] == s["lifts"][0]["agreement"]


def test_near_by_image_reaches_the_lift_and_the_bundle(native, clip, tmp_path):
    frames, masks = clip
    for value in (False, True):
        out = tmp_path / f"b{int(value)}"
        native.coarse(str(frames), str(masks), str(out), near_by_image=value, cache=str(tmp_path / "cache"))
        settings = json.loads((out / "reconstruction.json").read_text())["settings"]
        assert settings["near_legs_by_image"] is value


def test_masks_refuse_bad_boxes_and_write_nothing(native, clip, tmp_path):
    frames, _ = clip
    out = tmp_path / "masks"
    for box, frame, words in (([10, 10, 10, 40], 0, "covers nothing"),
                              ([900, 900, 950, 950], 0, "outside"),
                              ([10, 10, 60, 60], 99, "frame 99")):
        with pytest.raises(native.InputError, match=words):
            native.masks(str(frames), str(out), box=box, box_frame=frame)
        assert not out.exists()
    with pytest.raises(native.InputError, match="four numbers"):
        native.masks(str(frames), str(out), box=[1, 2, 3])


def _stroke_across_the_disc(mask, frame):
    """A background stroke through the middle of the disc of `mask` (frame `frame`)."""
    ys, xs = np.nonzero(mask)
    cx, cy = float(xs.mean()), float(ys.mean())
    return {"frame": frame, "points": [[cx - 40, cy], [cx + 40, cy]], "foreground": False,
            "radius": 3}, (int(round(cx)), int(round(cy)))


def test_strokes_correct_the_masks(native, clip, tmp_path):
    """masks(strokes=...): a background stroke across the disc on frame 3 clears it there and
    the rest of the disc stays; bad strokes are clear errors that write nothing."""
    import glob
    frames, masks = clip
    truth = [cv2.imread(p, 0) for p in sorted(glob.glob(str(masks / "*.png")))]
    stroke, (cx, cy) = _stroke_across_the_disc(truth[3], 3)
    out = tmp_path / "masks"
    native.masks(str(frames), str(out), box=box_around(truth[2]), box_frame=2, threads=2,
                 strokes=[stroke])
    made = cv2.imread(str(out / "00003.png"), 0)
    assert made[cy - 2:cy + 3, cx - 20:cx + 21].max() == 0  # cleared under the stroke
    rest = truth[3].copy()
    rest[cy - 4:cy + 5, :] = 0
    assert _iou(np.where(np.abs(np.arange(made.shape[0]) - cy)[:, None] > 4, made, 0), rest) > 0.8
    # without the stroke the middle is subject
    plain = tmp_path / "plain"
    native.masks(str(frames), str(plain), box=box_around(truth[2]), box_frame=2, threads=2)
    assert cv2.imread(str(plain / "00003.png"), 0)[cy, cx] > 0

    bad = tmp_path / "bad"
    for strokes, words in (([dict(stroke, frame=99)], "stroke 1 is on frame 99"),
                           ([{"frame": 0}], "stroke 1 needs \"points\""),
                           ([stroke, dict(stroke, points=[[5000, 10]])], "stroke 2 has the point"),
                           ([{"frame": 0, "points": [[1, 2]], "foreground": "no"}], "foreground"),
                           ([object()], "list of dicts")):
        with pytest.raises(native.InputError, match=words):
            native.masks(str(frames), str(bad), box=box_around(truth[2]), strokes=strokes)
        assert not bad.exists()
    # strokes correct masks made from a box: a phase given mask files refuses them
    with pytest.raises(native.InputError, match="give box="):
        native.coarse(str(frames), str(masks), str(tmp_path / "b"), strokes=[stroke],
                      cache=str(tmp_path / "cache"))
