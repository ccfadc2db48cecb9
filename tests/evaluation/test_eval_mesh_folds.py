"""The rest shape's folds (s3o_eval.surface.face_pairs, folded_fraction) and their place in an
evaluation: a smooth closed mesh has none, a crumpled one has them where it was crumpled."""
import os

import numpy as np
import pytest

import eval_scenes as scenes
from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate
from s3o_eval.surface import face_pairs, folded_fraction
from s3o_eval.synthetic import write_bundle, write_data, render_masks


def test_face_pairs_meet_every_edge_of_a_closed_mesh_once():
    V, F = scenes.uv_sphere(nu=12, nv=6)
    pairs = face_pairs(F)
    assert len(pairs) == 3 * len(F) // 2
    assert (pairs[:, 0] < pairs[:, 1]).all()
    # each pair shares exactly two vertices
    shared = [len(set(F[a]) & set(F[b])) for a, b in pairs]
    assert set(shared) == {2}


def test_face_pairs_leave_out_border_edges_and_edges_wound_the_same_way():
    assert len(face_pairs(np.array([[0, 1, 2]]))) == 0
    assert len(face_pairs(np.array([[0, 1, 2], [0, 2, 3]]))) == 1
    # the second face wound against the first: edge (0, 2) met as (0, 2), not (2, 0)
    assert len(face_pairs(np.array([[0, 1, 2], [0, 3, 2]]))) == 0
    assert face_pairs(np.zeros((0, 3), np.int64)).shape == (0, 2)


def test_a_smooth_sphere_and_a_flat_sheet_have_no_folds():
    V, F = scenes.uv_sphere(nu=24, nv=12)
    assert folded_fraction(V, F) == 0.0
    V, F = scenes.square(n=6)
    assert folded_fraction(V, F) == 0.0


def test_a_sheet_folded_back_on_itself_folds_along_one_edge():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    assert folded_fraction(V, F) == 0.0
    V[3] = [1, -0.2, 0.1]  # vertex 3 swung over the diagonal: the second face turns over
    assert folded_fraction(V, F) == 1.0
    V[3] = [0, 1, 0.9]     # bent by about 48 degrees: a crease, not a fold
    assert folded_fraction(V, F) == 0.0
    assert folded_fraction(V, F, cos_limit=0.9) == 1.0


def test_spikes_pushed_into_a_sphere_fold_its_edges_and_count_in_proportion():
    V, F = scenes.uv_sphere(nu=24, nv=12)
    pairs = face_pairs(F)
    rng = np.random.default_rng(0)
    crumpled = V.copy()
    chosen = rng.choice(np.arange(1, len(V) - 1), 20, replace=False)
    crumpled[chosen] *= -0.2  # each chosen vertex through the centre: its fan turns inside out
    f = folded_fraction(crumpled, F)
    assert 0.05 < f < 0.5
    # a vertex's fan folds on its own edges at least: at most 6 each, and the fan's rim
    touched = np.isin(F, chosen).any(1)
    near = touched[pairs[:, 0]] | touched[pairs[:, 1]]
    assert f * len(pairs) <= near.sum()
    # a degenerate face counts as folded
    flat = V.copy()
    flat[F[5]] = flat[F[5][0]]
    assert folded_fraction(flat, F) > 0


def sphere_bundle(path, canonical):
    V, F = scenes.uv_sphere(r=1.0, nu=16, nv=8, centre=(0, 0, 8.0))
    K = np.array([[120.0, 0, 80.0], [0, 120.0, 60.0], [0, 0, 1]])
    posed = np.stack([V, V])
    write_bundle(os.path.join(path, "b"), posed, F, K, image_size=(160, 120))
    if canonical is not None:
        np.save(os.path.join(path, "b", "canonical_vertices.npy"), np.asarray(canonical, np.float32))
    write_data(os.path.join(path, "d"), render_masks(posed, F, K, 160, 120))
    return V, F


def test_evaluate_reports_the_rest_shape_folds_when_the_bundle_has_it(tmp_path):
    V, F = scenes.uv_sphere(r=1.0, nu=16, nv=8, centre=(0, 0, 8.0))
    crumpled = V - V.mean(0)
    crumpled[[10, 40, 70]] *= -0.2
    sphere_bundle(str(tmp_path), crumpled)
    out = evaluate(str(tmp_path / "b"), str(tmp_path / "d"), flow=False)
    assert out["folded_edges"] == pytest.approx(100.0 * folded_fraction(crumpled, F))
    assert out["folded_edges"] > 0
    assert out["mIoU"] == pytest.approx(1.0, abs=1e-6)


def test_evaluate_without_canonical_vertices_has_no_fold_figure(tmp_path):
    sphere_bundle(str(tmp_path), None)
    assert "folded_edges" not in evaluate(str(tmp_path / "b"), str(tmp_path / "d"), flow=False)


def test_canonical_vertices_of_another_mesh_are_refused_naming_the_file(tmp_path):
    sphere_bundle(str(tmp_path), np.zeros((5, 3)))
    with pytest.raises(InputError, match="canonical_vertices.npy has 5 vertices"):
        evaluate(str(tmp_path / "b"), str(tmp_path / "d"), flow=False)
