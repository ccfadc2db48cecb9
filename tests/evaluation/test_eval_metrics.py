"""Each metric on cases with known answers."""
import numpy as np
import pytest

import eval_scenes as scenes
from s3o_eval import metrics, surface
from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate
from s3o_eval.synthetic import write_bundle

OFFSETS = [0, 4, 8, 12, 3, 20]


@pytest.fixture
def plate(tmp_path):
    data = tmp_path / "plate"
    V, F = scenes.plate_data(data, OFFSETS)
    return data, V, F


def test_a_perfect_bundle_scores_100_and_iou_1(plate, tmp_path):
    data, V, F = plate
    write_bundle(tmp_path / "b", V, F, scenes.K)
    out = evaluate(str(tmp_path / "b"), str(data))
    assert out["PCK-T"] == 100.0
    assert out["pairs_keypoints"] == len(OFFSETS) * (len(OFFSETS) - 1) * 16
    assert out["mIoU"] == 1.0 and out["IoU_min"] == 1.0


def test_a_bundle_that_does_not_move_scores_the_pairs_that_moved_less_than_the_threshold(plate, tmp_path):
    data, V, F = plate
    write_bundle(tmp_path / "b", np.repeat(V[:1], len(V), 0), F, scenes.K)
    out = evaluate(str(tmp_path / "b"), str(data))
    expect = scenes.expected_static_pck(OFFSETS)
    assert 0 < expect < 100
    assert out["PCK-T"] == pytest.approx(expect)
    assert evaluate(None, str(data), zero=True)["PCK-T"] == pytest.approx(expect)


def test_a_bundle_moving_twice_as_far_errs_by_the_motion(plate, tmp_path):
    data, V, F = plate
    V2, _ = scenes.plate_sequence([2 * o for o in OFFSETS])
    write_bundle(tmp_path / "b", V2, F, scenes.K)
    out = evaluate(str(tmp_path / "b"), str(data))
    # error = |2d - d| = |d| for a pair that moved d: the same pairs as the static bundle
    assert out["PCK-T"] == pytest.approx(scenes.expected_static_pck(OFFSETS))


def test_a_shifted_silhouette_has_the_iou_of_the_overlap(plate, tmp_path):
    data, V, F = plate
    K = scenes.K.copy()
    K[0, 2] += 3.0                                     # every projection 3 px to the right
    write_bundle(tmp_path / "b", V, F, K)
    out = evaluate(str(tmp_path / "b"), str(data))
    assert out["mIoU"] == pytest.approx(27 / 33)       # 30-px-wide square: overlap 27, union 33
    # a constant image shift moves every keypoint's transfer alike: all still correct
    assert out["PCK-T"] == 100.0


def test_iou_of_empty_masks_is_one():
    z = np.zeros((4, 4), bool)
    assert metrics.iou(z, z) == 1.0


def test_mask_pieces_counts_the_parts_a_bar_cuts_apart_and_ignores_specks():
    m = np.zeros((40, 60), bool)
    m[10:30, 10:50] = True
    assert metrics.mask_pieces(m) == 1
    m[:, 28:32] = False                                # a post in front of the subject
    assert metrics.mask_pieces(m) == 2
    m[0, 0] = True                                     # one pixel: under 1 % of the area
    assert metrics.mask_pieces(m) == 2
    assert metrics.mask_pieces(np.zeros((4, 4), bool)) == 0


def test_the_frames_whose_true_mask_is_cut_are_reported_apart(plate, tmp_path):
    import cv2
    from s3o_eval.io import load_mask, read_data
    data, V, F = plate
    path = read_data(str(data)).mask_path(2)
    m = load_mask(path).copy()
    xs = np.nonzero(m.any(axis=0))[0]
    m[:, xs[len(xs) // 2] - 1:xs[len(xs) // 2] + 2] = False   # frame 2's mask cut in two
    cv2.imwrite(path, m.astype(np.uint8) * 255)
    write_bundle(tmp_path / "b", V, F, scenes.K)
    out = evaluate(str(tmp_path / "b"), str(data))
    assert out["mask_pieces_per_frame"] == [1, 1, 2, 1, 1, 1]
    assert out["frames_whole_mask"] == len(OFFSETS) - 1
    assert out["mIoU_whole_mask"] == 1.0                # the model is right where the mask is whole
    assert out["mIoU"] < 1.0 and out["IoU_per_frame"][2] < 1.0


def test_chamfer_of_identical_meshes_is_zero_and_f_score_100():
    V, F = scenes.uv_sphere(centre=(0, 0, 5))
    seq = np.stack([V, V + [0.1, 0, 0]])
    r = metrics.chamfer_fscore(seq, F, seq, F)
    assert r["Chamfer"] < 1e-6 and r["F@2%"] == 100.0


def test_chamfer_and_f_score_of_parallel_squares_without_alignment():
    V, F = scenes.square()
    diag = np.sqrt(2.0)
    for d, f in [(0.01, 100.0), (0.05, 0.0)]:
        r = metrics.chamfer_fscore((V + [0, 0, d])[None], F, V[None], F, align=False)
        assert r["Chamfer"] == pytest.approx(100 * d / diag, rel=1e-6)
        assert r["F@2%"] == f


def test_f_score_of_half_the_surface():
    left, F = scenes.square()
    right, _ = scenes.square(x0=1.0)
    true_V = np.concatenate([left, right])
    true_F = np.concatenate([F, F + len(left)])
    r = metrics.chamfer_fscore(left[None], F, true_V[None], true_F, align=False, samples=4000)
    thr = 0.02 * np.sqrt(5.0)                          # 2% of the 2 x 1 box's diagonal
    recall = 0.5 + thr / 2                             # the right square's strip near the left one
    assert r["precision@2%"] == 100.0
    assert r["recall@2%"] == pytest.approx(100 * recall, abs=2.0)
    assert r["F@2%"] == pytest.approx(100 * 2 * recall / (1 + recall), abs=2.0)


def test_a_scaled_rotated_moved_mesh_scores_100_after_the_similarity_alignment():
    V, F = scenes.uv_sphere(r=0.5)
    V = V * [1.6, 1.0, 0.7]                            # an ellipsoid, so rotation matters
    gt = np.stack([V + [0, 0, 6], V @ scenes.rotation((0, 1, 0), 25).T + [0.3, 0, 6]])
    R = scenes.rotation((1, 2, 3), 15)
    s, t = 0.4, np.array([0.2, -0.1, 1.0])
    pred = s * gt @ R.T + t
    r = metrics.chamfer_fscore(pred, F, gt, F)         # same topology: closed-form alignment
    # not exactly 0: a point near a pole (32 triangles around it) may miss its own triangle among
    # the candidates and measure to a neighbour, a few millionths of the diagonal away
    assert r["Chamfer"] < 0.01 and r["F@2%"] == 100.0
    assert r["alignment"][0] == pytest.approx(1 / s)
    # another tessellation of the same surfaces: the ICP alignment
    V2, F2 = scenes.uv_sphere(r=0.5, nu=40, nv=20)
    V2 = V2 * [1.6, 1.0, 0.7]
    pred2 = s * np.stack([V2 + [0, 0, 6], V2 @ scenes.rotation((0, 1, 0), 25).T + [0.3, 0, 6]]) @ R.T + t
    r = metrics.chamfer_fscore(pred2, F2, gt, F)
    assert r["F@2%"] > 99.0 and r["Chamfer"] < 0.3
    assert r["alignment"][0] == pytest.approx(1 / s, rel=0.02)
    # without alignment the same prediction is far off
    assert metrics.chamfer_fscore(pred2, F2, gt, F, align=False)["F@2%"] < 10


def test_frame_aligned_f_score_counts_the_posed_shape_without_its_placement():
    V, F = scenes.uv_sphere(r=0.5)
    V = V * [1.6, 1.0, 0.7]
    gt = np.stack([V + [0, 0, 6], V @ scenes.rotation((0, 1, 0), 25).T + [0.3, 0, 6]])
    # the right shape in each frame, but its size and place drift between the frames
    pred = np.stack([gt[0], 1.5 * gt[1] @ scenes.rotation((1, 0, 0), 30).T + [0.5, 0.2, 0]])
    whole = metrics.chamfer_fscore(pred, F, gt, F)
    each = metrics.frame_aligned_fscore(pred, F, gt, F)
    assert whole["F@2%"] < 50                          # one similarity cannot fit both frames
    assert each["F@2%_frame_aligned"] == 100.0 and each["Chamfer_frame_aligned"] < 0.01
    assert each["F@2%_frame_aligned_per_frame"] == [100.0, 100.0]
    # a wrong shape stays wrong, however it is aligned
    flat = pred * [1, 1, 0.3]
    assert metrics.frame_aligned_fscore(flat, F, gt, F)["F@2%_frame_aligned"] < 60


def test_skeleton_metrics():
    rng = np.random.default_rng(0)
    true = np.stack([rng.uniform(-1, 1, (10, 3)) * 3 for _ in range(3)])
    r = metrics.skeleton_metrics(true.copy(), true, body_length=2.0)
    assert r["CD-J2J"] == 0.0 and r["joints"] == r["joints_true"] == 10
    shifted = true + [0.01, 0, 0]                      # much less than the joints' spacing
    assert metrics.skeleton_metrics(shifted, true, 2.0)["CD-J2J"] == pytest.approx(0.005)
    # a missing joint: its true joint counts the distance to the nearest remaining one
    r = metrics.skeleton_metrics(true[:, :9], true, 1.0)
    d = np.linalg.norm(true[:, 9:10] - true[:, :9], axis=2).min(1)
    assert r["CD-J2J"] == pytest.approx(np.mean(0.5 * d / 10))


def test_skeleton_metrics_with_a_similarity_per_frame_leave_out_where_the_model_stands():
    rng = np.random.default_rng(2)
    true = np.stack([rng.uniform(-1, 1, (8, 3)) * 3 for _ in range(2)])
    # the right joints in each frame, but frame 1 placed, turned and scaled otherwise
    R = scenes.rotation((0, 0, 1), 40)
    pred = np.stack([true[0], 2.0 * true[1] @ R.T + [1.0, -0.5, 0.2]])
    undo = [(1.0, np.eye(3), np.zeros(3)), (0.5, R.T, -0.5 * np.array([1.0, -0.5, 0.2]) @ R)]
    assert metrics.skeleton_metrics(pred, true, 2.0)["CD-J2J"] > 0.1
    assert metrics.skeleton_metrics(pred, true, 2.0, undo)["CD-J2J"] == pytest.approx(0.0, abs=1e-12)
    # a wrong articulation stays wrong, however each frame is aligned
    bent = pred.copy()
    bent[:, 3] += [0.4, 0, 0]
    assert metrics.skeleton_metrics(bent, true, 2.0, undo)["CD-J2J"] > 0.005
    with pytest.raises(InputError, match="1 alignments for 2 frames"):
        metrics.skeleton_metrics(pred, true, 2.0, undo[:1])


def test_true_joint_error_is_each_true_joints_distance_to_the_nearest_predicted():
    rng = np.random.default_rng(1)
    true = np.stack([rng.uniform(-1, 1, (6, 3)) * 3 for _ in range(2)])
    assert metrics.skeleton_metrics(true.copy(), true, 2.0)["true_joint_error"] == [0.0] * 6
    # joint 4 missing from the prediction: only it is off, by its distance to the nearest other
    pred = np.delete(true, 4, axis=1)
    err = metrics.skeleton_metrics(pred, true, 2.0)["true_joint_error"]
    want = np.linalg.norm(true[:, 4:5] - pred, axis=2).min(1).mean() / 2.0
    assert err[4] == pytest.approx(want) and want > 0
    assert [e for j, e in enumerate(err) if j != 4] == [0.0] * 5


def test_pck_t_by_distance_bands_the_transfers_by_frames_apart():
    t = [(0, 1, 0, None, None, True), (1, 0, 0, None, None, False),   # 1 apart: half right
         (0, 5, 2, None, None, True),                                  # 5 apart: still the first band
         (0, 6, 2, None, None, False), (20, 5, 1, None, None, True),  # 6 and 15 apart
         (0, 40, 3, None, None, True)]                                 # 40 apart
    assert metrics.pck_t_by_distance(t) == {"1-5": {"PCK-T": pytest.approx(200 / 3), "pairs": 3},
                                            "6-15": {"PCK-T": 50.0, "pairs": 2},
                                            "31+": {"PCK-T": 100.0, "pairs": 1}}
    assert metrics.pck_t_by_distance([]) == {}


def test_bundle_joints_count_a_shared_point_once():
    bones = [{"name": "a", "parent": -1, "head": [0, 0, 0], "tail": [1, 0, 0]},
             {"name": "b", "parent": 0, "head": [1, 0, 0], "tail": [2, 0, 0]},
             {"name": "c", "parent": 0, "head": [0, 1, 0], "tail": [0, 2, 0]}]
    G = np.tile(np.eye(4), (2, 3, 1, 1))
    G[1, :, 0, 3] = 5.0
    J = metrics.bundle_joints(bones, G)
    assert J.shape == (2, 5, 3)
    assert np.allclose(J[1] - J[0], [5, 0, 0])


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(50, 3))
    R = scenes.rotation((0.3, -1, 0.5), 70)
    s, R2, t = surface.umeyama(X, 2.5 * X @ R.T + [1, 2, 3])
    assert s == pytest.approx(2.5) and np.allclose(R2, R) and np.allclose(t, [1, 2, 3])


def test_grid_nearest_neighbours_equal_brute_force():
    V, F = scenes.uv_sphere(nu=64, nv=32)
    rng = np.random.default_rng(3)
    Q, _ = surface.sample_surface(V * 1.01, F, 3000, rng)
    R, _ = surface.sample_surface(V, F, 3000, rng)
    for k in (1, 6):
        i0, d0 = surface.knn_brute(Q, R, k)
        i1, d1 = surface.knn(Q, R, k)
        assert np.allclose(d0, d1) and (i0 == i1).mean() > 0.999


def test_closest_point_on_a_triangle():
    a, b, c = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    for p, q in [((0.2, 0.2, 1), (0.2, 0.2, 0)), ((-1, -1, 0), (0, 0, 0)), ((2, -1, 0), (1, 0, 0)),
                 ((0.5, -2, 0), (0.5, 0, 0)), ((1, 1, 0), (0.5, 0.5, 0)), ((-1, 0.5, 3), (0, 0.5, 0))]:
        assert np.allclose(surface.closest_point_on_triangles(np.array([p], float), a, b, c), [q])


def _leg_truth():
    """A true skeleton with a body and two legs of two bones (joints: 0 hip, 1-2 leg a,
    3-4 leg b), posed in 2 frames (the second moved by +1 in x)."""
    bones = [{"name": "body", "parent": -1, "head_joint": 5, "tail_joint": 0},
             {"name": "leg_a_0", "parent": 0, "head_joint": 0, "tail_joint": 1},
             {"name": "leg_a_1", "parent": 1, "head_joint": 1, "tail_joint": 2},
             {"name": "leg_b_0", "parent": 0, "head_joint": 0, "tail_joint": 3},
             {"name": "leg_b_1", "parent": 3, "head_joint": 3, "tail_joint": 4}]
    J = np.array([[0, 0, 0], [0, -1, 0.2], [0, -2, 0.2], [0, -1, -0.2], [0, -2, -0.2], [-1, 0, 0]], float)
    return bones, np.stack([J, J + [1, 0, 0]])


def test_leg_bones_counts_each_legs_chain_up_to_its_branch():
    true_bones, true_joints = _leg_truth()
    # predicted: root body; leg a as two bones, leg b as one, each hanging from the body
    bones = [{"name": "r", "parent": -1, "head": [-1, 0, 0], "tail": [0, 0, 0]},
             {"name": "a0", "parent": 0, "head": [0, 0, 0], "tail": [0, -1, 0.2]},
             {"name": "a1", "parent": 1, "head": [0, -1, 0.2], "tail": [0, -2.1, 0.2]},
             {"name": "b0", "parent": 0, "head": [0, 0, 0], "tail": [0, -2, -0.2]}]
    G = np.tile(np.eye(4), (2, 4, 1, 1))
    G[1, :, 0, 3] = 1.0
    legs = metrics.leg_bones(bones, G, true_bones, true_joints)
    assert {n: c for n, (c, _) in legs.items()} == {"a": 2, "b": 1}
    assert legs["a"][1] == pytest.approx(0.1) and legs["b"][1] == pytest.approx(0.0)
    # one predicted leaf for two true legs: the nearer takes it, the other has none (and with
    # no branch left, leg a's chain runs up to the root)
    legs = metrics.leg_bones(bones[:3], G[:, :3], true_bones, true_joints)
    assert legs["a"][0] == 3 and legs["b"] == (0, None)
    # a truth without named legs gives nothing to count
    assert metrics.leg_bones(bones, G, [{"name": "body", "parent": -1}], true_joints) == {}


def test_pck_t_per_keypoint_splits_the_transfers_by_keypoint(plate, tmp_path):
    data, V, F = plate
    write_bundle(tmp_path / "b", V, F, scenes.K)
    per = evaluate(str(tmp_path / "b"), str(data))["PCK-T_per_keypoint"]
    assert len(per) == 16 and all(v["PCK-T"] == 100.0 for v in per.values())
    assert sum(v["pairs"] for v in per.values()) == len(OFFSETS) * (len(OFFSETS) - 1) * 16
    # Constructed transfers: keypoint 3 right twice of three, keypoint 7 never, 5 not transferred.
    t = [(0, 1, 3, None, None, True), (1, 0, 3, None, None, False), (0, 2, 3, None, None, True),
         (0, 1, 7, None, None, False)]
    assert metrics.pck_t_per_keypoint(t) == {"3": {"PCK-T": pytest.approx(200 / 3), "pairs": 3},
                                             "7": {"PCK-T": 0.0, "pairs": 1}}
    # The bands of frames apart add up to the same transfers (the plate's frames: OFFSETS).
    bands = evaluate(str(tmp_path / "b"), str(data))["PCK-T_by_distance"]
    assert bands and all(v["PCK-T"] == 100.0 for v in bands.values())
    assert sum(v["pairs"] for v in bands.values()) == len(OFFSETS) * (len(OFFSETS) - 1) * 16
    # The still bundle: every keypoint's share weighs into the whole PCK-T by its pairs.
    write_bundle(tmp_path / "s", np.repeat(V[:1], len(V), 0), F, scenes.K)
    out = evaluate(str(tmp_path / "s"), str(data))
    per = out["PCK-T_per_keypoint"]
    whole = sum(v["PCK-T"] * v["pairs"] for v in per.values()) / sum(v["pairs"] for v in per.values())
    assert whole == pytest.approx(out["PCK-T"])
