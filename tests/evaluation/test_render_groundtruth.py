"""scripts/render_groundtruth: every file with consistent shapes, keypoints that project from
the posed vertices, masks that match Blender's own picture, a ground truth that is itself a
perfect bundle, and exit code 2 on bad input."""
import json
import os

import numpy as np
import pytest

from eval_common import CHECK_BUNDLE, DATA, PY, REPO, need, need_blender, run
from s3o_eval import metrics
from s3o_eval.evaluation import evaluate
from s3o_eval.raster import project, rasterize
from s3o_eval.synthetic import write_bundle
from s3o_render import verify

RENDER = REPO / "scripts" / "render_groundtruth"


def load(clip):
    g = clip / "groundtruth"
    return {n: np.load(g / f"{n}.npy") for n in ("intrinsics", "extrinsics", "posed_vertices", "faces")}


def test_every_file_is_there_with_consistent_shapes(creature_clip):
    assert verify.problems(str(creature_clip)) == []
    gt = load(creature_clip)
    T, N = gt["posed_vertices"].shape[:2]
    assert T == 4 and N > 1000
    meta = json.load(open(creature_clip / "meta.json"))
    assert meta["frames"] == 4 and meta["resolution"] == [192, 108] and meta["fps"] == 24.0
    assert meta["sequence"] == "creature"
    assert (creature_clip.parent / "creature.blend").stat().st_size > 10000     # --blend saved the scene
    E = gt["extrinsics"].astype(np.float64)
    for t in range(T):
        R = E[t, :3, :3]
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-5) and np.linalg.det(R) == pytest.approx(1, abs=1e-5)
    assert (gt["posed_vertices"][..., 2] > 0).all()
    sk = json.load(open(creature_clip / "groundtruth" / "skeleton.json"))
    joints = np.load(creature_clip / "groundtruth" / "joints.npy")
    assert joints.shape == (T, len(sk["joints"]), 3) and sk["parents"].count(-1) == 1
    for j in range(len(sk["parents"])):               # a tree: every joint reaches the root
        seen, k = set(), j
        while k != -1:
            assert k not in seen
            seen.add(k)
            k = sk["parents"][k]
    assert len(sk["bones"]) in (16, 20)
    # the mesh is closed and its faces wind counter-clockwise seen from outside: positive volume
    V0 = np.load(creature_clip / "groundtruth" / "canonical_vertices.npy").astype(np.float64)
    F = gt["faces"]
    vol = np.einsum("ij,ij->i", V0[F[:, 0]], np.cross(V0[F[:, 1]], V0[F[:, 2]])).sum() / 6
    assert vol > 0


def test_keypoints_and_masks_come_from_the_posed_vertices(creature_clip):
    import cv2
    gt = load(creature_clip)
    kv = json.load(open(creature_clip / "groundtruth" / "keypoint_vertices.json"))
    assert kv["names"][:1] == ["paw_fl"] and "tail_tip" in kv["names"] and "nose" in kv["names"]
    ann = json.load(open(creature_clip / "keypoints.json"))
    assert set(ann) == {"annotations"}
    for a in ann["annotations"]:
        t = a["frame"]
        V, K = gt["posed_vertices"][t].astype(np.float64), gt["intrinsics"][t].astype(np.float64)
        xy, _ = project(V[kv["vertex_ids"]], K)
        assert np.allclose(a["keypoints_xy"], xy, atol=1e-3)
        assert 0 < sum(a["visible"]) <= len(a["visible"])
        mask = cv2.imread(str(creature_clip / "masks" / f"{t:05d}.png"), cv2.IMREAD_UNCHANGED)
        assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
        fid, _, _ = rasterize(V, gt["faces"], K, 192, 108)
        assert ((mask > 127) == (fid >= 0)).all()
        # Blender's own picture of the subject (alpha) agrees with the mask: the camera model holds
        rgba = cv2.imread(str(creature_clip / "frames" / f"{t:05d}.png"), cv2.IMREAD_UNCHANGED)
        assert rgba.shape == (108, 192, 4)
        assert metrics.iou(rgba[..., 3] > 127, mask > 127) > 0.95


def test_the_ground_truth_is_a_perfect_bundle(creature_clip, tmp_path):
    gt = load(creature_clip)
    g = creature_clip / "groundtruth"
    sk = json.load(open(g / "skeleton.json"))
    bones = [{"name": b["name"], "parent": b["parent"], "head": b["head"], "tail": b["tail"]} for b in sk["bones"]]
    b = tmp_path / "bundle"
    write_bundle(b, gt["posed_vertices"], gt["faces"], gt["intrinsics"], bones=bones,
                 G=np.load(g / "bone_transforms.npy"), image_size=(192, 108))
    np.save(b / "canonical_vertices.npy", np.load(g / "canonical_vertices.npy"))
    np.save(b / "skin_weights.npy", np.load(g / "skin_weights.npy"))
    if CHECK_BUNDLE.exists():
        r = run([PY, CHECK_BUNDLE, b, "--strict-kinematic"])
        assert r.returncode == 0, r.stdout
    out = evaluate(str(b), str(creature_clip), samples=500)
    assert out["PCK-T"] == 100.0 and out["mIoU"] == 1.0
    assert out["Chamfer"] < 1e-3 and out["F@2%"] == 100.0
    assert out["CD-J2J"] < 1e-6 and out["joints"] == out["joints_true"] and out["bones"] == out["bones_true"]
    # each true joint by its skeleton.json name, each on a predicted one
    assert list(out["true_joint_error"]) == sk["joints"] and max(out["true_joint_error"].values()) < 1e-6
    assert "F@2%_frame_aligned" not in out              # only when asked: it costs a pass per frame
    r = run([PY, REPO / "scripts" / "evaluate", b, creature_clip, "--frame-aligned", "--samples", "500"])
    assert r.returncode == 0, r.stderr
    assert "each frame aligned on its own: Chamfer 0.00 %, F@2% 100.0 %" in r.stdout, r.stdout
    assert "CD-J2J each frame aligned on its own: 0.000" in r.stdout, r.stdout
    far = [ln for ln in r.stdout.splitlines() if ln.startswith("  farthest true joints ")]
    assert len(far) == 1 and far[0].count(" 0.000") == 3, r.stdout


def test_a_mesh_sequence_renders_to_a_video_with_a_ground_plane(tmp_path):
    need_blender()
    npz = DATA / "meshseq" / "horse-gallop.npz"
    need(npz, "the horse-gallop mesh sequence")
    out = tmp_path / "horse"
    r = run([PY, RENDER, "--subject", npz, "--frames", "3", "--sweep", "30", "--size", "160x96", "--video",
             "--zoom", "1.3", "--keypoint-every", "2", "--out", out])
    assert r.returncode == 0, r.stdout + r.stderr
    assert verify.problems(str(out)) == [] and not (out / "frames").exists()
    import cv2
    cap = cv2.VideoCapture(str(out / "video.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 3
    ok, img = cap.read()
    assert ok and img.shape == (96, 160, 3)
    gt = load(out)
    assert gt["posed_vertices"].shape == (3, 8431, 3) and gt["faces"].shape == (16843, 3)
    f = gt["intrinsics"][:, 0, 0]
    assert f[2] / f[0] == pytest.approx(1.3, rel=1e-4)
    assert [a["frame"] for a in json.load(open(out / "keypoints.json"))["annotations"]] == [0, 2]
    assert "joints.npy" not in os.listdir(out / "groundtruth")
    # a textured ground: the background is not one colour
    assert img[:20].std() > 2.0


def test_bad_inputs_exit_2(tmp_path):
    def bad(*args):
        r = run([PY, RENDER, *args])
        assert r.returncode == 2, r.stdout + r.stderr
        assert r.stderr.strip().startswith("render_groundtruth: "), r.stderr
        return r.stderr
    out = ["--out", tmp_path / "o"]
    assert "--frames" in bad("--subject", "creature", "--frames", "0", "--sweep", "10", *out)
    assert "nothing.npz" in bad("--subject", tmp_path / "nothing.npz", "--frames", "2", "--sweep", "10", *out)
    assert "--size" in bad("--subject", "creature", "--frames", "2", "--sweep", "10", "--size", "big", *out)
    assert "--sweep" in bad("--subject", "creature", "--frames", "2", "--sweep", "400", *out)
    (tmp_path / "file").write_text("x")
    assert "not a folder" in bad("--subject", "creature", "--frames", "2", "--sweep", "10", "--out", tmp_path / "file")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    assert "refusing" in bad("--subject", "creature", "--frames", "2", "--sweep", "10", "--out", tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").exists()
    bad("--frames", "2", "--sweep", "10", *out)
    need_blender()
    np.savez(tmp_path / "nofaces.npz", vertices=np.zeros((2, 3, 3), np.float32))
    err = bad("--subject", tmp_path / "nofaces.npz", "--frames", "2", "--sweep", "10", "--size", "64x48", *out)
    assert "faces" in err
    assert not (tmp_path / "o").exists()
