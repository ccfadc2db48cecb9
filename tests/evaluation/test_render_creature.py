"""The creature and the camera as numbers (no Blender): seeds, skeleton, skinning, walk cycle."""
import math

import numpy as np
import pytest

from s3o_render import camera, creature, meshseq, options, textures


def test_a_seed_gives_the_same_creature_and_seeds_differ():
    a, b = creature.params_from_seed(5), creature.params_from_seed(5)
    assert a == b
    assert creature.params_from_seed(6) != a
    segs = {creature.params_from_seed(s).leg_segments for s in range(1, 12)}
    gaits = {creature.params_from_seed(s).gait for s in range(1, 12)}
    assert segs == {2, 3} and gaits == {"walk", "trot"}


@pytest.mark.parametrize("seed", [0, 1, 2, 7])
def test_skeleton_is_a_quadruped_tree(seed):
    p = creature.params_from_seed(seed)
    bones = creature.skeleton(p)
    names = [b.name for b in bones]
    assert len(set(names)) == len(names)
    assert [b.parent for b in bones].count(-1) == 1
    assert all(b.parent < j for j, b in enumerate(bones))
    for part in ("body", "chest", "neck_0", "head", "tail_2"):
        assert part in names
    for leg in creature.LEGS:
        assert sum(n.startswith(f"leg_{leg}_") for n in names) == p.leg_segments
    # left legs on the left (+y), front legs ahead of hind legs
    head = {b.name: b.head for b in bones}
    assert head["leg_fl_0"][1] > 0 > head["leg_fr_0"][1]
    assert head["leg_fl_0"][0] > head["leg_hl_0"][0]


def test_walk_cycle_keeps_joints_together_and_moves_the_feet():
    p = creature.params_from_seed(2)
    bones = creature.skeleton(p)
    times = np.arange(24) / 24.0
    R, trans = creature.walk_cycle(p, bones, times)
    G = creature.forward_kinematics(bones, R, trans)
    for t in range(len(times)):
        for j, b in enumerate(bones):
            if b.parent >= 0:     # the child's head is where the parent carries that point
                h = np.r_[b.head, 1.0]
                assert np.allclose(G[t, j] @ h, G[t, b.parent] @ h, atol=1e-9)
    paw = [j for j, b in enumerate(bones) if b.name == f"leg_fl_{p.leg_segments - 1}"][0]
    tip = np.array([(G[t, paw] @ np.r_[bones[paw].tail, 1])[:3] - trans[t] for t in range(len(times))])
    assert np.ptp(tip[:, 0]) > 0.1 * p.leg_length       # the foot swings back and forth
    assert trans[-1, 0] > trans[0, 0]                   # and the creature walks forward


def test_skin_weights_rows_sum_to_one_with_at_most_four_bones():
    p = creature.params_from_seed(1)
    bones = creature.skeleton(p)
    rng = np.random.default_rng(0)
    V = np.concatenate([b.head + rng.normal(scale=0.05, size=(30, 3)) for b in bones])
    W = creature.skin_weights(V, bones)
    assert np.allclose(W.sum(1), 1) and (W >= 0).all() and ((W > 0).sum(1) <= 4).all()
    # a point on a bone's axis, midway, belongs mostly to that bone
    mid = np.array([0.5 * (b.head + b.tail) for b in bones])
    assert (creature.skin_weights(mid, bones).argmax(1) == np.arange(len(bones))).mean() > 0.9


def test_camera_conventions():
    M = camera.look_at((0, -5, 1), (0, 0, 1))
    E = camera.opencv_extrinsics(M)
    p = E @ np.array([0.0, 0, 1, 1])                   # the target: straight ahead
    assert p[2] == pytest.approx(5) and np.allclose(p[:2], 0)
    up = E @ np.array([0.0, 0, 2, 1])                  # above the target: y negative (y down)
    left = E @ np.array([-1.0, 0, 1, 1])               # to the camera's left: x negative
    assert up[1] < 0 and left[0] < 0
    C = camera.orbit(np.zeros((5, 3)), 4.0, 90, 0)
    d0, d1 = C[0, :3, 3], C[-1, :3, 3]
    assert math.degrees(math.acos(d0 @ d1 / 16)) == pytest.approx(90)
    assert camera.focal_lengths(100, 2.0, 3) == pytest.approx([100, 141.421356, 200])


def test_textures_tile_and_uvs_cover_every_corner():
    rng = np.random.default_rng(0)
    n = textures.periodic_noise(64, rng, 2, 8)
    assert abs(n.mean()) < 1e-9 and n.std() == pytest.approx(1)
    img = textures.coat(1, 0.1, 64)
    assert img.shape == (64, 64, 3) and img.min() >= 0 and img.max() <= 1 and img.std() > 0.05
    V = rng.normal(size=(20, 3))
    F = rng.integers(0, 20, (30, 3))
    assert textures.box_uv(V, F, 0.5).shape == (30, 3, 2)


def test_mesh_sequence_keypoints_on_a_box_quadruped(tmp_path):
    body = np.array([[x, y, z] for x in (-1, 1) for y in (-0.2, 0.2) for z in (0.6, 1.0)])
    legs = np.array([[x, y, z] for x in (-0.9, 0.9) for y in (-0.15, 0.15) for z in (0.0, 0.25, 0.5)])
    V = np.concatenate([body, legs, [[1.3, 0, 1.2], [-1.4, 0, 0.8]]])
    names, ids = meshseq.keypoint_vertices(V)
    got = dict(zip(names, ids))
    assert V[got["nose"], 0] == 1.3 and V[got["tail_tip"], 0] == -1.4
    assert V[got["paw_fl"]].tolist() == [0.9, 0.15, 0.0]
    assert V[got["paw_hr"]].tolist() == [-0.9, -0.15, 0.0]
    np.savez(tmp_path / "s.npz", vertices=V[None, :, [1, 2, 0]], faces=np.array([[0, 1, 2]]))
    Vb, F = meshseq.load(str(tmp_path / "s.npz"))
    assert np.allclose(Vb[0], V - [0, 0, V[:, 2].min()])


def test_options_are_checked():
    a = options.parse(["--subject", "creature", "--frames", "3", "--sweep", "90", "--out", "x"])
    assert (a.width, a.height, a.engine_id) == (854, 480, "BLENDER_WORKBENCH")
    assert options.parse(options.to_argv(a)).sweep == 90
    for bad in (["--frames", "0"], ["--sweep", "-1"], ["--size", "4x4"], ["--zoom", "9"], ["--alpha"]):
        argv = ["--subject", "creature", "--frames", "3", "--sweep", "90", "--out", "x"] + bad
        with pytest.raises(options.OptionsError):
            options.parse(argv)
