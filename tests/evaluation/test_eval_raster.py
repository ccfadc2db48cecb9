"""The rasteriser: pixel-centre rule, depth test, and pixel-for-pixel agreement with pckt.py."""
import importlib.util

import numpy as np

from eval_common import DATA, PCKT, need
from eval_scenes import H, K, W
from s3o_eval import raster, synthetic


def test_square_covers_exactly_the_pixels_whose_centres_are_inside():
    V, F = synthetic.plate((50.0, 40.0), 10.0, K)       # x, y in [40, 60] x [30, 50]
    fid, bary, depth = raster.rasterize(V, F, K, W, H)
    cov = fid >= 0
    assert cov.sum() == 400
    assert cov[30:50, 40:60].all()
    assert np.allclose(depth[cov], 10.0)
    assert np.isinf(depth[~cov]).all()
    assert np.allclose(bary[cov].sum(1), 1.0)


def test_nearer_surface_wins_and_a_tie_goes_to_the_lower_face():
    far, F = synthetic.plate((50.0, 40.0), 10.0, K, depth=20.0, n=2)
    near, _ = synthetic.plate((55.0, 40.0), 10.0, K, depth=10.0, n=2)
    V = np.concatenate([far, near])
    FF = np.concatenate([F, F + 4])                     # faces 0-1 far, 2-3 near
    fid, _, depth = raster.rasterize(V, FF, K, W, H)
    assert fid[35, 50] >= 2 and abs(depth[35, 50] - 10.0) < 1e-6   # both cover it: the near one wins
    assert fid[35, 42] in (0, 1)                          # only the far one covers it
    # the same triangle twice: the first (lower id) keeps the pixel
    tri = np.concatenate([F[:1], F[:1]])
    fid, _, _ = raster.rasterize(far, tri, K, W, H)
    assert set(np.unique(fid)) == {-1, 0}


def test_triangles_behind_the_camera_are_skipped():
    V, F = synthetic.plate((50.0, 40.0), 10.0, K)
    V = V.copy()
    V[0, 2] = -1.0
    fid, _, _ = raster.rasterize(V, F, K, W, H)
    used = set(np.unique(fid)) - {-1}
    assert used and not any(0 in F[f] for f in used)


def test_matches_the_reference_rasteriser_pixel_for_pixel():
    need(PCKT, "the reference evaluator pckt.py")
    spec = importlib.util.spec_from_file_location("pckt", PCKT)
    pckt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pckt)
    rng = np.random.default_rng(1)
    # overlapping random triangles at random depths: many ties of edges and occlusions
    V = np.concatenate([rng.uniform([-2, -1.2, 4], [2, 1.2, 9], (300, 3))])
    F = rng.integers(0, len(V), (200, 3))
    Kr = np.array([[200.0, 0, 96.0], [0, 200.0, 54.0], [0, 0, 1]])
    a = pckt.raster(V, F, Kr, 192, 108)
    b = raster.rasterize(V, F, Kr, 192, 108)
    assert (a[0] == b[0]).all()
    assert np.array_equal(a[1], b[1])
    if (DATA / "meshseq" / "horse-gallop.npz").exists():
        d = np.load(DATA / "meshseq" / "horse-gallop.npz")
        Vh = d["vertices"][0].astype(np.float64)
        Vc = np.stack([Vh[:, 2], -Vh[:, 1] + 0.7, Vh[:, 0] + 3.0], 1)
        Kh = np.array([[300.0, 0, 128.0], [0, 300.0, 96.0], [0, 0, 1]])
        a = pckt.raster(Vc, d["faces"], Kh, 256, 192)
        b = raster.rasterize(Vc, d["faces"], Kh, 256, 192)
        assert (a[0] == b[0]).all() and np.array_equal(a[1], b[1])
