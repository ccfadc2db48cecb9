"""Bundles and data folders made in numpy, for tests and the benchmark.

- fan_bundle: a crude mesh fitted to each mask of a data folder (a dome over a polar fan around
  the mask's centroid, one topology for every frame), so that PCK-T and IoU are nontrivial and
  can be compared with the reference evaluator on real sequences.
- write_bundle / write_data: the minimal files the evaluators read.
"""
import json
import os

import numpy as np

from .raster import rasterize


def write_bundle(path, V, F, K, bones=None, G=None, image_size=None, extra=None):
    """Writes posed_vertices (T, N, 3), faces (F, 3), intrinsics (T, 3, 3) and a
    reconstruction.json; bones and G (T, B, 4, 4) when given."""
    os.makedirs(path, exist_ok=True)
    V = np.asarray(V, np.float32)
    np.save(os.path.join(path, "posed_vertices.npy"), V)
    np.save(os.path.join(path, "faces.npy"), np.asarray(F, np.int32))
    K = np.asarray(K, np.float32)
    if K.ndim == 2:
        K = np.repeat(K[None], V.shape[0], 0)
    np.save(os.path.join(path, "intrinsics.npy"), K)
    meta = {"format": "s3o-bundle", "version": 1, "frames": [f"{t:05d}.png" for t in range(V.shape[0])],
            "bones": bones or [], "phases": {}, "settings": {}, "fps": None}
    if image_size:
        meta["image_size"] = list(image_size)
    if G is not None:
        np.save(os.path.join(path, "bone_transforms.npy"), np.asarray(G, np.float32))
    meta.update(extra or {})
    with open(os.path.join(path, "reconstruction.json"), "w") as f:
        json.dump(meta, f)


def write_png_masks(path, masks):
    import cv2
    os.makedirs(path, exist_ok=True)
    for t, m in enumerate(masks):
        cv2.imwrite(os.path.join(path, f"{t:05d}.png"), np.where(m, 255, 0).astype(np.uint8))


def write_data(path, masks, annotations=None, fps=24.0):
    """A data folder: masks/%05d.png, meta.json and keypoints.json (annotations as
    [{"frame", "keypoints_xy", "visible"}])."""
    write_png_masks(os.path.join(path, "masks"), masks)
    H, W = masks[0].shape
    meta = {"sequence": os.path.basename(os.path.normpath(path)), "frames": len(masks), "resolution": [W, H],
            "source": "synthetic (s3o_eval.synthetic)", "keypoint_frames": len(annotations or []), "fps": fps}
    with open(os.path.join(path, "meta.json"), "w") as f:
        json.dump(meta, f)
    if annotations is not None:
        ann = [{"frame": int(a["frame"]), "keypoints_xy": np.asarray(a["keypoints_xy"], float).tolist(),
                "visible": [bool(v) for v in a["visible"]]} for a in annotations]
        with open(os.path.join(path, "keypoints.json"), "w") as f:
            json.dump({"annotations": ann}, f)


def default_intrinsics(W, H, f=None):
    f = f or 1.2 * max(W, H)
    return np.array([[f, 0, W / 2.0], [0, f, H / 2.0], [0, 0, 1.0]])


def fan_mesh(angles=48, rings=6):
    """Topology of a polar fan: vertex 0 the centre, then `rings` rings of `angles` vertices.
    Returns faces (F, 3)."""
    A, S = angles, rings
    ring = lambda s, a: 1 + (s - 1) * A + (a % A)
    faces = [(0, ring(1, a), ring(1, a + 1)) for a in range(A)]
    for s in range(1, S):
        for a in range(A):
            p, q, r, u = ring(s, a), ring(s, a + 1), ring(s + 1, a), ring(s + 1, a + 1)
            faces += [(p, r, u), (p, u, q)]
    return np.array(faces, np.int64)


def fan_fit(mask, K, depth=10.0, bulge=0.15, angles=48, rings=6):
    """Camera-space vertices of the fan fitted to one mask: for each angle the farthest
    foreground pixel from the centroid, the rings evenly between, and a dome in depth (centre
    nearer by `bulge` of `depth`) so that depths vary over each face."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        c, r = np.array([K[0, 2], K[1, 2]]), np.full(angles, 1.0)
    else:
        px, py = xs + 0.5, ys + 0.5
        c = np.array([px.mean(), py.mean()])
        ang = np.arctan2(py - c[1], px - c[0])
        rad = np.hypot(px - c[0], py - c[1])
        bins = np.floor((ang + np.pi) / (2 * np.pi) * angles).astype(int) % angles
        r = np.zeros(angles)
        np.maximum.at(r, bins, rad + 0.5)
        # empty bins (thin shapes) take their neighbours' radius
        for _ in range(angles):
            if (r > 0).all():
                break
            r = np.where(r > 0, r, np.maximum(np.roll(r, 1), np.roll(r, -1)))
        r = np.maximum(r, 1.0)
    theta = (np.arange(angles) + 0.5) / angles * 2 * np.pi - np.pi
    uv = [c]
    zs = [depth * (1 - bulge)]
    for s in range(1, rings + 1):
        f = s / rings
        uv.append(c + f * r[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1))
        zs.append(np.full(angles, depth * (1 - bulge * (1 - f * f))))
    uv = np.vstack([uv[0][None]] + uv[1:])
    z = np.concatenate([[zs[0]]] + zs[1:])
    X = (uv[:, 0] - K[0, 2]) * z / K[0, 0]
    Y = (uv[:, 1] - K[1, 2]) * z / K[1, 1]
    return np.stack([X, Y, z], 1)


def fan_bundle(data_dir, out_dir, angles=48, rings=6):
    """Writes the fan bundle of a data folder's masks to out_dir. Returns out_dir."""
    from .io import load_mask, read_data
    data = read_data(data_dir)
    W, H = data.size
    K = default_intrinsics(W, H)
    V = np.stack([fan_fit(load_mask(p), K, angles=angles, rings=rings) for p in data.mask_paths])
    write_bundle(out_dir, V, fan_mesh(angles, rings), K, image_size=(W, H))
    return out_dir


def plate(center_xy, half_px, K, depth=10.0, n=4):
    """A flat square plate facing the camera: vertices (n*n, 3) camera space whose projection is
    the axis-aligned square of side 2*half_px around center_xy, and faces (2(n-1)^2, 3)."""
    g = np.linspace(-half_px, half_px, n)
    u, v = np.meshgrid(center_xy[0] + g, center_xy[1] + g)
    X = (u.ravel() - K[0, 2]) * depth / K[0, 0]
    Y = (v.ravel() - K[1, 2]) * depth / K[1, 1]
    V = np.stack([X, Y, np.full(X.shape, depth)], 1)
    F = []
    for r in range(n - 1):
        for c in range(n - 1):
            a, b, d, e = r * n + c, r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1
            F += [(a, d, e), (a, e, b)]
    return V, np.array(F, np.int64)


def render_masks(V, F, K, W, H):
    """Masks (T, H, W) bool of a mesh sequence under the rasteriser's pixel-centre rule."""
    K = np.asarray(K, float)
    if K.ndim == 2:
        K = np.repeat(K[None], len(V), 0)
    return np.stack([rasterize(V[t], F, K[t], W, H)[0] >= 0 for t in range(len(V))])
