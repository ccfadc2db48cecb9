"""A captured mesh sequence as a subject (numpy only).

The .npz holds `vertices` (T, N, 3) and `faces` (F, 3) with y up and z forward (as
../shared/data/meshseq/horse-gallop.npz); it is turned into Blender's axes (x forward, y left,
z up), standing on z = 0. Keypoints are chosen by geometry on the first frame, for a quadruped
facing forward: the lowest point of each leg (hoof), a point on the outer side of each leg at a
quarter of the height (knee), the foremost point (nose), the highest point on each side of the
head (ears) and the hindmost point (tail tip).
"""
import numpy as np

from .errors import SubjectError


def load(path):
    """Returns vertices (T, N, 3) float64 in Blender axes and faces (F, 3) int64."""
    try:
        d = np.load(path, allow_pickle=False)
        V, F = np.asarray(d["vertices"], np.float64), np.asarray(d["faces"], np.int64)
    except KeyError as e:
        raise SubjectError(f"{path} has no array {e}; it needs 'vertices' (T, N, 3) and 'faces' (F, 3).")
    except Exception as e:
        raise SubjectError(f"{path} is not a readable .npz file ({type(e).__name__}: {e}).")
    if V.ndim != 3 or V.shape[2] != 3 or V.shape[0] < 1:
        raise SubjectError(f"{path}: 'vertices' has shape {V.shape}, expected (T, N, 3).")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or F.min() < 0 or F.max() >= V.shape[1]:
        raise SubjectError(f"{path}: 'faces' has shape {F.shape} or indices outside [0, {V.shape[1]}).")
    if not np.isfinite(V).all():
        raise SubjectError(f"{path}: 'vertices' holds non-finite values.")
    Vb = V[..., [2, 0, 1]]                 # (x, y, z) y-up z-forward -> Blender (z, x, y)
    Vb[..., 2] -= Vb[..., 2].min()
    return Vb, F


def keypoint_vertices(V):
    """(names, vertex ids) on the rest frame V (N, 3), Blender axes."""
    height = V[:, 2].max() - V[:, 2].min()
    z0 = V[:, 2].min()
    legs = np.nonzero(V[:, 2] < z0 + 0.35 * height)[0]
    xmid = V[legs, 0].mean()
    names, ids = [], []
    quads = {"fl": (1, 1), "fr": (1, -1), "hl": (-1, 1), "hr": (-1, -1)}
    for q, (fwd, side) in quads.items():
        sel = legs[(np.sign(V[legs, 0] - xmid) == fwd) & (np.sign(V[legs, 1]) == side)]
        if len(sel) == 0:
            sel = legs
        names.append(f"paw_{q}")
        ids.append(int(sel[V[sel, 2].argmin()]))
    for q, (fwd, side) in quads.items():
        sel = legs[(np.sign(V[legs, 0] - xmid) == fwd) & (np.sign(V[legs, 1]) == side)]
        band = sel[np.abs(V[sel, 2] - (z0 + 0.25 * height)) < 0.04 * height] if len(sel) else sel
        if len(band) == 0:
            band = sel if len(sel) else legs
        names.append(f"knee_{q}")
        ids.append(int(band[(side * V[band, 1]).argmax()]))
    names.append("nose")
    ids.append(int(V[:, 0].argmax()))
    length = V[:, 0].max() - V[:, 0].min()
    head = np.nonzero(V[:, 0] > V[:, 0].max() - 0.3 * length)[0]
    for nm, side in (("ear_l", 1), ("ear_r", -1)):
        sel = head[side * V[head, 1] > 0.005 * length]
        if len(sel) == 0:
            sel = head
        names.append(nm)
        ids.append(int(sel[V[sel, 2].argmax()]))
    names.append("tail_tip")
    ids.append(int(V[:, 0].argmin()))
    return names, ids


def smooth_targets(V, frames):
    """Camera targets (len(frames), 3): the centroid per frame, straightened by a least-squares
    line through time so that the camera does not shake with the gait."""
    c = np.array([V[t].mean(0) for t in frames])
    if len(c) < 3:
        return c
    t = np.arange(len(c), dtype=float)
    A = np.stack([t, np.ones_like(t)], 1)
    coef, *_ = np.linalg.lstsq(A, c, rcond=None)
    return A @ coef
