"""Coordinates: from the bundle's spaces to the Blender world the rig lives in (numpy only).

Bundle spaces (../shared/BUNDLE.md): camera space is OpenCV's (x right, y down, z forward);
canonical space is the model's rest space; G[t, b] (bone_transforms) maps canonical to camera.

The Blender world chosen for an animator (addon/README.md says the same):
- A (4x4, world_from_canonical) turns the rest shape upright: world +z is the mean "up" of the
  cameras seen from the canonical space, world +y their mean viewing direction (so the footage
  camera looks along +y like Blender's front view), and the rest mesh stands on z = 0, centred
  on x = y = 0.
- anchor "ROOT" (default): the root bone stays at rest for good and the camera moves, as the
  inverse of the root's motion: world_from_camera[t] = A @ inv(G[t, root]).
- anchor "CAMERA": the camera stays where it is at frame 0 and the root moves:
  world_from_camera[t] = A @ inv(G[0, root]).
Either way a posed point is world_from_camera[t] @ G[t, b] @ X, so the rig seen through the
Blender camera is the bundle seen through its camera. Blender's camera looks down its -z with y
up: OpenCV's camera axes rotated 180 degrees about x (CV_TO_BLENDER_CAMERA).
"""
import numpy as np

CV_TO_BLENDER_CAMERA = np.diag([1.0, -1.0, -1.0, 1.0])
ANCHORS = ("ROOT", "CAMERA")


def polar_rotation(m):
    """Nearest rotation to each 3x3 of m (..., 3, 3) (polar decomposition by SVD, det +1)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


def _unit(v, fallback):
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else np.asarray(fallback, float)


def world_from_canonical(bone_transforms, root, canonical_vertices):
    """A (4, 4): canonical to Blender world, upright by the cameras' mean up, on the floor.

    bone_transforms (T, B, 4, 4), root: index of the root bone, canonical_vertices (N, 3).
    """
    r = polar_rotation(np.asarray(bone_transforms[:, root, :3, :3], float))  # (T, 3, 3)
    # Row k of the camera-from-canonical rotation is camera axis k seen in canonical space.
    up = _unit(-r[:, 1, :].mean(0), [0.0, -1.0, 0.0])
    fwd = r[:, 2, :].mean(0)
    fwd = fwd - up * float(fwd @ up)
    if np.linalg.norm(fwd) < 1e-6:  # cameras look straight up or down: any level direction
        fwd = np.cross(up, [1.0, 0.0, 0.0])
        if np.linalg.norm(fwd) < 1e-6:
            fwd = np.cross(up, [0.0, 1.0, 0.0])
    fwd = _unit(fwd, [0.0, 0.0, 1.0])
    right = np.cross(fwd, up)
    rot = np.stack([right, fwd, up])  # rows: world x, y, z in canonical coordinates
    a = np.eye(4)
    a[:3, :3] = rot
    v = np.asarray(canonical_vertices, float) @ rot.T
    if len(v):
        lo, hi = v.min(0), v.max(0)
        a[:3, 3] = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return a


def world_from_camera(bone_transforms, root, a, anchor="ROOT"):
    """(T, 4, 4): OpenCV camera space of frame t to the Blender world (see the module doc)."""
    g = np.asarray(bone_transforms[:, root], float)
    if anchor == "ROOT":
        return a @ np.linalg.inv(g)
    if anchor == "CAMERA":
        return np.broadcast_to(a @ np.linalg.inv(g[0]), g.shape).copy()
    raise ValueError(f"anchor must be one of {ANCHORS}, not {anchor!r}")


def bone_world_poses(bone_transforms, a, cam):
    """P (T, B, 4, 4): world rest point to world posed point, P = cam[t] @ G[t, b] @ inv(A)."""
    g = np.asarray(bone_transforms, float)
    return cam[:, None] @ g @ np.linalg.inv(a)[None, None]


def pose_basis(poses, rest, parents):
    """Blender pose channels (matrix_basis) reproducing world poses P on an armature at identity.

    poses (T, B, 4, 4) from bone_world_poses; rest (B, 4, 4) Bone.matrix_local; parents (B,) with
    -1 for the root. Blender builds pose = pose_parent @ inv(rest_parent) @ rest @ basis and the
    deform matrix pose @ inv(rest); so basis = inv(rest) @ inv(P_parent) @ P @ rest.
    """
    rest = np.asarray(rest, float)
    rest_inv = np.linalg.inv(rest)
    rel = poses.copy()
    for b, p in enumerate(parents):
        if p >= 0:
            rel[:, b] = np.linalg.inv(poses[:, p]) @ poses[:, b]
    return rest_inv[None] @ rel @ rest[None]


def matrix_to_quaternion(r):
    """Unit quaternions (..., 4) as (w, x, y, z) of rotations r (..., 3, 3) (Shepperd's method)."""
    r = np.asarray(r, float)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack([tr, m00, m11, m22], -1)
    k = cand.argmax(-1)
    # s = 4 |q_k| for the largest component q_k, so no branch divides by a small number.
    s = 2.0 * np.sqrt(np.maximum(1.0 + 2.0 * cand.max(-1) - tr, 1e-300))
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    branches = [
        np.stack([s / 4, d21 / s, d02 / s, d10 / s], -1),
        np.stack([d21 / s, s / 4, s01 / s, s02 / s], -1),
        np.stack([d02 / s, s01 / s, s / 4, s12 / s], -1),
        np.stack([d10 / s, s02 / s, s12 / s, s / 4], -1),
    ]
    q = np.select([(k == i)[..., None] for i in range(4)], branches)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def continuous_quaternions(q):
    """Flip signs along axis 0 so consecutive quaternions (T, ..., 4) stay on one hemisphere."""
    q = q.copy()
    for t in range(1, len(q)):
        flip = (q[t] * q[t - 1]).sum(-1) < 0
        q[t][flip] *= -1
    return q


def decompose(m):
    """Location (..., 3), rotation quaternion (..., 4) wxyz, scale (..., 3) of affine m (..., 4, 4)
    such that m = T(loc) @ R(quat) @ S(scale), as Blender composes pose channels."""
    m = np.asarray(m, float)
    loc = m[..., :3, 3].copy()
    lin = m[..., :3, :3]
    scale = np.linalg.norm(lin, axis=-2)
    safe = np.where(scale > 1e-12, scale, 1.0)
    rot = polar_rotation(lin / safe[..., None, :])
    return loc, matrix_to_quaternion(rot), scale


def blender_camera(intrinsics, image_size, sensor_width=36.0):
    """Blender camera settings that project like the pinhole intrinsics (T, 3, 3), original pixels.

    Returns dict: lens (T,), shift_x (T,), shift_y (T,), sensor_width, sensor_fit 'HORIZONTAL',
    pixel_aspect (x, y) for the scene (one per scene, so the median fx/fy of the clip).
    With a horizontal sensor fit Blender maps the sensor width to the image width W, so
    fx = lens / sensor_width * W; pixel aspect y/x = fx / fy stretches the rows; the view plane
    moves by shift * W (in x pixels) so the optical axis lands at (cx, cy).
    """
    k = np.asarray(intrinsics, float)
    w, h = float(image_size[0]), float(image_size[1])
    if w <= 0 or h <= 0:
        raise ValueError("image size must be positive")
    fx, fy, cx, cy = k[:, 0, 0], k[:, 1, 1], k[:, 0, 2], k[:, 1, 2]
    ratio = float(np.median(fx / np.where(fy > 0, fy, 1.0)))
    if not np.isfinite(ratio) or ratio <= 0:
        ratio = 1.0
    aspect = (1.0, ratio) if ratio >= 1.0 else (1.0 / ratio, 1.0)
    ycor = aspect[1] / aspect[0]  # equals fx / fy
    return {
        "lens": fx * sensor_width / w,
        "shift_x": (w / 2.0 - cx) / w,
        "shift_y": (cy - h / 2.0) * ycor / w,
        "sensor_width": sensor_width,
        "sensor_fit": "HORIZONTAL",
        "pixel_aspect": aspect,
    }


def project(k, x):
    """Pixels (..., 2) of camera-space points x (..., 3) under intrinsics k (3, 3)."""
    z = np.where(np.abs(x[..., 2]) > 1e-12, x[..., 2], 1e-12)
    u = k[0, 0] * x[..., 0] / z + k[0, 1] * x[..., 1] / z + k[0, 2]
    v = k[1, 1] * x[..., 1] / z + k[1, 2]
    return np.stack([u, v], -1)
