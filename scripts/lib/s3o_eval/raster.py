"""Vectorised z-buffer rasteriser, numpy only (it also runs inside Blender's Python).

Pixel convention (../shared/BUNDLE.md): continuous coordinates, (0, 0) the top-left corner of
the frame, pixel (x, y) has its centre at (x + 0.5, y + 0.5); a pixel belongs to a triangle
when its centre lies inside or on its edges.

It reproduces the reference evaluator's rasteriser (../shared/tools/pckt.py `raster`) pixel for
pixel: the same pixel-centre sampling, inclusive edges, both windings drawn, triangles with a
vertex at z <= 1e-6 skipped, perspective-correct depth, and the lower face index winning a depth
tie. Instead of one Python iteration per face it expands every face's bounding box into
candidate pixels in large numpy batches and resolves the depth test with one sort per batch.
"""
import numpy as np

Z_NEAR = 1e-6


def project(V, K):
    """V (N, 3) camera space, K (3, 3) -> pixels (N, 2) and depth (N,); depth clamped at Z_NEAR."""
    V = np.asarray(V, np.float64)
    K = np.asarray(K, np.float64)
    z = np.maximum(V[:, 2], Z_NEAR)
    x = K[0, 0] * V[:, 0] / z + K[0, 2]
    y = K[1, 1] * V[:, 1] / z + K[1, 2]
    return np.stack([x, y], 1), z


def rasterize(V, F, K, W, H, batch=1 << 20):
    """Per-pixel visible face, barycentrics and depth of a triangle mesh.

    V (N, 3) float camera space, F (M, 3) int, K (3, 3) pixels, W and H the frame size.
    Returns fid (H, W) int64 (-1 = background), bary (H, W, 3) float64 (weights of F[fid]'s
    three vertices in screen space, as the reference evaluator), depth (H, W) float64 (inf on
    background).
    """
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64).reshape(-1, 3)
    fid = np.full(H * W, -1, np.int64)
    zbuf = np.full(H * W, np.inf)
    bary = np.zeros((H * W, 3))
    if len(F) == 0 or W <= 0 or H <= 0:
        return fid.reshape(H, W), bary.reshape(H, W, 3), zbuf.reshape(H, W)
    P, z = project(V, K)
    tri = P[F]                       # (M, 3, 2)
    zt = z[F]                        # (M, 3)
    front = (V[F][:, :, 2] > Z_NEAR).all(1)
    # Candidate pixels: those whose centre k + 0.5 lies within the triangle's bounding box
    # (exact: x - 0.5 is representable for any pixel coordinate), clamped to the frame.
    with np.errstate(invalid="ignore"):
        lo, hi = np.nan_to_num(tri.min(1), nan=-1.0), np.nan_to_num(tri.max(1), nan=-1.0)
        x0 = np.clip(np.ceil(lo[:, 0] - 0.5), 0, W - 1).astype(np.int64)
        x1 = np.clip(np.floor(hi[:, 0] - 0.5), 0, W - 1).astype(np.int64)
        y0 = np.clip(np.ceil(lo[:, 1] - 0.5), 0, H - 1).astype(np.int64)
        y1 = np.clip(np.floor(hi[:, 1] - 0.5), 0, H - 1).astype(np.int64)
    ax, ay = tri[:, 0, 0], tri[:, 0, 1]
    bx, by = tri[:, 1, 0], tri[:, 1, 1]
    cx, cy = tri[:, 2, 0], tri[:, 2, 1]
    den = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
    finite = np.isfinite(tri).all((1, 2))
    # A triangle lying wholly outside the frame was clamped onto a border row or column, where
    # no pixel centre can be inside it: skip it (the result is the same, only faster).
    with np.errstate(invalid="ignore"):
        onscreen = ((tri[:, :, 0].max(1) >= 0.5) & (tri[:, :, 0].min(1) <= W - 0.5)
                    & (tri[:, :, 1].max(1) >= 0.5) & (tri[:, :, 1].min(1) <= H - 0.5))
    ok = front & finite & onscreen & (x1 >= x0) & (y1 >= y0) & (np.abs(den) >= 1e-12)
    faces = np.nonzero(ok)[0]        # ascending: batches keep face order, so ties go to the lower id
    nx = x1 - x0 + 1
    npx = nx * (y1 - y0 + 1)
    coef = np.stack([by - cy, cx - bx, cy - ay, ax - cx, cx, cy, den, nx, x0, y0], 1)
    start = 0
    while start < len(faces):
        cum = np.cumsum(npx[faces[start:]])
        stop = start + max(1, int(np.searchsorted(cum, batch, side="right")))
        fs = faces[start:stop]
        start = stop
        counts = npx[fs]
        total = int(counts.sum())
        frep = np.repeat(fs, counts)
        local = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
        c = coef[frep]               # one gather of every per-face constant
        nxr = c[:, 7].astype(np.int64)
        px = c[:, 8].astype(np.int64) + local % nxr
        py = c[:, 9].astype(np.int64) + local // nxr
        xs = px + 0.5
        ys = py + 0.5
        # the reference evaluator's formula, term by term, so that edge pixels agree exactly
        l0 = (c[:, 0] * (xs - c[:, 4]) + c[:, 1] * (ys - c[:, 5])) / c[:, 6]
        l1 = (c[:, 2] * (xs - c[:, 4]) + c[:, 3] * (ys - c[:, 5])) / c[:, 6]
        l2 = 1 - l0 - l1
        inside = (l0 >= 0) & (l1 >= 0) & (l2 >= 0)
        if not inside.any():
            continue
        frep, l0, l1, l2 = frep[inside], l0[inside], l1[inside], l2[inside]
        pix = (py * W + px)[inside]
        zf = zt[frep]
        zz = 1.0 / (l0 / zf[:, 0] + l1 / zf[:, 1] + l2 / zf[:, 2] + 1e-12)
        # nearest per pixel within the batch; lexsort is stable and candidates come in face
        # order, so among equal depths the lowest face id comes first
        order = np.lexsort((zz, pix))
        pix, zz, frep = pix[order], zz[order], frep[order]
        l0, l1, l2 = l0[order], l1[order], l2[order]
        first = np.ones(len(pix), bool)
        first[1:] = pix[1:] != pix[:-1]
        pix, zz, frep = pix[first], zz[first], frep[first]
        win = zz < zbuf[pix]         # strict: an earlier batch (lower face ids) keeps a tie
        pix = pix[win]
        zbuf[pix] = zz[win]
        fid[pix] = frep[win]
        bary[pix] = np.stack([l0[first][win], l1[first][win], l2[first][win]], -1)
    return fid.reshape(H, W), bary.reshape(H, W, 3), zbuf.reshape(H, W)


def silhouette(V, F, K, W, H):
    """Boolean (H, W) coverage of the mesh under the pixel-centre rule."""
    return rasterize(V, F, K, W, H)[0] >= 0
