"""The model's motion against the footage, where no truth is needed (so on clips without
keypoints too):

- flow agreement: how far the posed surface lands from where the footage's own optical flow
  carries it between consecutive frames. A model that follows the subject moves its visible
  vertices as the flow does (dog: about half a pixel); one that slides over the subject or
  jumps between poses does not (breakdance: several pixels, more than the flow itself).
- bone jumps: steps in which a bone turns further in one frame than a body does, which an
  animator sees as a bone spinning in the keyframes.

The flow is OpenCV's DIS, computed here from the frames (the judge stays independent of what it
judges), at no more than FLOW_SIZE pixels on the long side.
"""
import numpy as np

from .errors import InputError
from .raster import project

FLOW_SIZE = 480        # long side of the frames the flow is computed on
FLOW_CHECK = 1.0       # forward-backward disagreement (pixels of that size) that makes a pixel unreliable
JUMP_DEGREES = 60.0    # a bone turning more than this between consecutive frames jumps


def dense_flow(a, b):
    """Forward flow a -> b and its reliability, in the pixels of a and b.

    a, b: BGR uint8 images of one size. Returns flow (H, W, 2) float32 and valid (H, W) bool:
    the flow and the backward flow agree within FLOW_CHECK pixels of the computed size."""
    import cv2
    if a is None or b is None or a.shape != b.shape:
        raise InputError("two frames of one size are needed for the optical flow.")
    H, W = a.shape[:2]
    s = min(1.0, FLOW_SIZE / max(H, W))
    size = (max(1, round(W * s)), max(1, round(H * s)))
    ga = cv2.cvtColor(cv2.resize(a, size, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY)
    gb = cv2.cvtColor(cv2.resize(b, size, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY)
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    fwd = dis.calc(ga, gb, None)
    bwd = dis.calc(gb, ga, None)
    h, w = ga.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    back = cv2.remap(bwd, xs + fwd[..., 0], ys + fwd[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=(np.nan, np.nan))
    valid = np.linalg.norm(fwd + back, axis=2) < FLOW_CHECK
    flow = cv2.resize(fwd, (W, H), interpolation=cv2.INTER_LINEAR) / s
    valid = cv2.resize(valid.astype(np.uint8), (W, H), interpolation=cv2.INTER_NEAREST) > 0
    return flow.astype(np.float32), valid


def flow_agreement(posed_V, K, visible, frame, mask):
    """The posed surface's motion against the footage's flow, frame pair by frame pair.

    posed_V (T, N, 3) camera space, K (T, 3, 3); visible(t) -> the vertex ids seen in frame t
    (those of the rendered faces); frame(t) -> BGR image; mask(t) -> boolean true mask. For each
    pair (t, t + 1): the median, over the vertices visible in t that project inside t's mask onto
    a reliable flow pixel, of |pi_{t+1}(X) - pi_t(X) - flow_t(pi_t(X))| in original pixels.
    Returns {"flow_error" (median over the pairs, None when no pair has points),
    "flow_error_per_pair" (T - 1, None for a pair without points), "flow_magnitude" (the
    median flow there, for scale)}."""
    T = posed_V.shape[0]
    errors, magnitudes = [], []
    nxt = frame(0) if T > 1 else None
    for t in range(T - 1):
        cur, nxt = nxt, frame(t + 1)
        if cur is None or nxt is None:
            raise InputError(f"frame {t if cur is None else t + 1} of the footage cannot be read.")
        flow, valid = dense_flow(cur, nxt)
        H, W = valid.shape
        m = mask(t)
        if m.shape != (H, W):
            raise InputError(f"frame {t} of the footage is {W}x{H}, its mask {m.shape[1]}x{m.shape[0]}.")
        ids = np.asarray(visible(t), np.int64)
        uv0 = project(posed_V[t][ids], K[t])[0]
        uv1 = project(posed_V[t + 1][ids], K[t + 1])[0]
        x, y = np.floor(uv0[:, 0]).astype(np.int64), np.floor(uv0[:, 1]).astype(np.int64)
        inside = (x >= 0) & (y >= 0) & (x < W) & (y < H) & np.isfinite(uv1).all(1)
        x, y, uv0, uv1 = x[inside], y[inside], uv0[inside], uv1[inside]
        keep = valid[y, x] & m[y, x]
        if not keep.any():
            errors.append(None)
            magnitudes.append(None)
            continue
        f = flow[y[keep], x[keep]]
        errors.append(float(np.median(np.linalg.norm(uv1[keep] - uv0[keep] - f, axis=1))))
        magnitudes.append(float(np.median(np.linalg.norm(f, axis=1))))
    have = [e for e in errors if e is not None]
    mags = [m for m in magnitudes if m is not None]
    return {"flow_error": float(np.median(have)) if have else None,
            "flow_error_per_pair": errors,
            "flow_magnitude": float(np.median(mags)) if mags else None}


def bone_jumps(G, degrees=JUMP_DEGREES):
    """Steps in which a bone turns by more than `degrees` between consecutive frames.

    G (T, B, 4, 4): the bundle's bone transforms (canonical to camera space). Returns
    {"bone_jumps": count, "bone_steps": B (T - 1), "bone_jump_frames": the frames t whose step
    to t + 1 has a jump}."""
    G = np.asarray(G, np.float64)
    if G.ndim != 4 or G.shape[2:] != (4, 4):
        raise InputError("bone transforms must have the shape (T, B, 4, 4).")
    R = G[:, :, :3, :3]
    if len(R) < 2:
        return {"bone_jumps": 0, "bone_steps": 0, "bone_jump_frames": []}
    # The turn between frames: R_t^T R_{t+1} per bone, its angle from the trace. The columns
    # carry the root's scale, so normalise them first.
    R = R / np.linalg.norm(R, axis=2, keepdims=True).clip(1e-12)
    step = np.einsum("tbji,tbjk->tbik", R[:-1], R[1:])
    cos = np.clip((np.trace(step, axis1=2, axis2=3) - 1) / 2, -1, 1)
    jumps = np.degrees(np.arccos(cos)) > degrees
    return {"bone_jumps": int(jumps.sum()), "bone_steps": int(jumps.size),
            "bone_jump_frames": [int(t) for t in np.nonzero(jumps.any(1))[0]]}
