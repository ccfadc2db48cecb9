"""The model's motion against the footage (s3o_eval.motion): the flow agreement and the bone
jumps, on scenes with known answers."""
import os

import cv2
import numpy as np
import pytest

import eval_scenes as scenes
from s3o_eval import motion, synthetic
from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate
from s3o_eval.synthetic import write_bundle

OFFSETS = [0, 4, 8, 11]  # the plate's x, pixels


def noise(shape, seed):
    """A texture the optical flow can follow: smoothed uniform noise, BGR uint8."""
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.uniform(0, 255, shape + (3,)).astype(np.float32), (0, 0), 1.5)
    return np.clip((img - img.mean()) * 3 + 128, 0, 255).astype(np.uint8)


HALF, N = 30.0, 11  # a plate large and fine enough that most of its vertices lie inside it


def plate_clip(path, offsets):
    """A data folder of a textured plate translating along x over a still textured
    background (frames, masks), and the plate's vertices (T, N*N, 3) and faces."""
    V, F = zip(*(synthetic.plate((70.0 + o, 60.0), HALF, scenes.K, 10.0, N) for o in offsets))
    V, F = np.stack(V), F[0]
    masks = synthetic.render_masks(V, F, scenes.K, scenes.W, scenes.H)
    synthetic.write_data(path, masks)
    bg, tex = noise((scenes.H, scenes.W), 1), noise((scenes.H, scenes.W + 40), 2)
    os.makedirs(os.path.join(path, "frames"))
    for t, o in enumerate(offsets):
        img = bg.copy()
        img[masks[t]] = np.roll(tex, o, axis=1)[:, 20:20 + scenes.W][masks[t]]
        cv2.imwrite(os.path.join(path, "frames", f"{t:05d}.png"), img)
    return V, F


@pytest.fixture
def footage(tmp_path):
    data = tmp_path / "plate"
    V, F = plate_clip(str(data), OFFSETS)
    return data, V, F


def test_dense_flow_follows_a_translation_and_trusts_where_it_is_seen_in_both():
    a = noise((120, 200), 3)
    b = np.roll(a, (2, 3), axis=(0, 1))  # content moves 3 right, 2 down
    flow, valid = motion.dense_flow(a, b)
    inner = (slice(20, 100), slice(20, 180))
    assert np.abs(np.median(flow[inner], axis=(0, 1)) - [3, 2]).max() < 0.3
    assert valid[inner].mean() > 0.9
    with pytest.raises(InputError):
        motion.dense_flow(a, b[:60])


def test_a_surface_moving_with_the_footage_agrees_with_its_flow_and_one_left_behind_does_not(footage, tmp_path):
    data, V, F = footage
    moving = tmp_path / "moving"
    write_bundle(moving, V, F, scenes.K)
    still = tmp_path / "still"
    write_bundle(still, np.repeat(V[:1], len(V), 0), F, scenes.K)
    a, b = evaluate(moving, data), evaluate(still, data)
    assert len(a["flow_error_per_pair"]) == len(OFFSETS) - 1
    assert a["flow_error"] < 0.5, a["flow_error_per_pair"]
    # Left behind, the surface is off by the plate's step (4, 4, 3 px) in every pair.
    steps = np.diff(OFFSETS)
    assert np.allclose(b["flow_error_per_pair"], steps, atol=0.6), b["flow_error_per_pair"]
    assert abs(a["flow_magnitude"] - np.median(steps)) < 0.6
    # Without its frames the data has no flow to compare with; asked not to, neither.
    assert "flow_error" not in evaluate(moving, data, flow=False)
    os.rename(data / "frames", tmp_path / "elsewhere")
    assert "flow_error" not in evaluate(moving, data)


def test_bone_jumps_count_the_steps_that_turn_too_far():
    def rot_z(deg, scale=1.0):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        G = np.eye(4)
        G[:3, :3] = scale * np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        return G
    T = 5
    G = np.zeros((T, 2, 4, 4))
    for t in range(T):
        G[t, 0] = rot_z(90 if t == 2 else 0, scale=2.0)  # the root's scale does not count
        G[t, 1] = rot_z(10 * t)                            # a steady turn
    out = motion.bone_jumps(G)
    assert out == {"bone_jumps": 2, "bone_steps": 8, "bone_jump_frames": [1, 2]}
    assert motion.bone_jumps(G, degrees=95)["bone_jumps"] == 0
    assert motion.bone_jumps(G[:1])["bone_steps"] == 0
    with pytest.raises(InputError):
        motion.bone_jumps(np.zeros((3, 2, 3, 3)))
