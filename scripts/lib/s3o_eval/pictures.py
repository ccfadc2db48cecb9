"""Overlays a person would rather look at than read (cv2).

Per chosen frame: the footage, the true mask's outline (white), the reprojected mesh (blue tint,
its visible faces' edges, yellow outline), the skeleton (cyan bones, joints), and the keypoints
transferred from the first annotated frame (filled green when correct, red when wrong, each
joined to its true position, a white ring). An overview.jpg puts the frames side by side.
"""
import os

import numpy as np

from . import metrics
from .io import read_frame
from .raster import project, rasterize


def choose_frames(data, count=4):
    ann = sorted({a["frame"] for a in data.annotations})
    pool = ann[1:] if len(ann) > 1 else list(range(data.num_frames))
    idx = np.unique(np.linspace(0, len(pool) - 1, min(count, len(pool))).round().astype(int))
    return [pool[i] for i in idx]


def _edges_of(F, faces):
    e = np.concatenate([F[faces][:, [0, 1]], F[faces][:, [1, 2]], F[faces][:, [2, 0]]])
    return np.unique(np.sort(e, 1), axis=0)


def draw_frame(img, t, data, bundle, gt_mask, pck):
    import cv2
    H, W = gt_mask.shape
    out = img.copy() if img is not None else np.full((H, W, 3), 96, np.uint8)
    lines = [f"frame {t}"]
    if bundle is not None:
        V, F, K = bundle.posed_vertices[t], bundle.faces, bundle.intrinsics[t]
        fid, _, _ = rasterize(V, F, K, W, H)
        sil = fid >= 0
        tint = out.copy()
        tint[sil] = (0.65 * tint[sil] + 0.35 * np.array([255, 128, 0])).astype(np.uint8)
        out = tint
        visible = np.unique(fid[sil])
        if 0 < len(visible) <= 6000:
            P = project(V, K)[0]
            e = _edges_of(F, visible)
            seg = np.round(P[e] * 16).astype(np.int32)
            layer = out.copy()
            cv2.polylines(layer, list(seg), False, (80, 40, 0), 1, cv2.LINE_AA, shift=4)
            out = cv2.addWeighted(layer, 0.5, out, 0.5, 0)
        cs, _ = cv2.findContours(sil.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, cs, -1, (0, 230, 255), 1, cv2.LINE_AA)
        lines.append(f"IoU {metrics.iou(sil, gt_mask):.3f}")
        if bundle.bone_transforms is not None and bundle.bones:
            G = bundle.bone_transforms[t]
            for b, bone in enumerate(bundle.bones):
                h = (G[b] @ np.r_[bone["head"], 1.0])[:3]
                tl = (G[b] @ np.r_[bone["tail"], 1.0])[:3]
                ph, pt = project(np.stack([h, tl]), K)[0]
                if np.isfinite([ph, pt]).all():
                    cv2.line(out, tuple(np.round(ph * 16).astype(int)), tuple(np.round(pt * 16).astype(int)),
                             (255, 255, 0), 2, cv2.LINE_AA, shift=4)
                    cv2.circle(out, tuple(np.round(ph * 16).astype(int)), 3 * 16, (255, 255, 255), -1,
                               cv2.LINE_AA, shift=4)
    cs, _ = cv2.findContours(gt_mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(out, cs, -1, (255, 255, 255), 1, cv2.LINE_AA)
    if pck and pck["transfers"]:
        ref = min(i for i, *_ in pck["transfers"])
        mine = [x for x in pck["transfers"] if x[0] == ref and x[1] == t]
        for _, _, k, pred, tar, ok in mine:
            if not (np.isfinite(pred).all() and np.abs(pred).max() < 1e5):
                continue
            p = tuple(np.round(pred * 16).astype(int))
            q = tuple(np.round(tar * 16).astype(int))
            col = (0, 200, 0) if ok else (0, 0, 230)
            cv2.line(out, p, q, col, 1, cv2.LINE_AA, shift=4)
            cv2.circle(out, q, 5 * 16, (255, 255, 255), 1, cv2.LINE_AA, shift=4)
            cv2.circle(out, p, 4 * 16, col, -1, cv2.LINE_AA, shift=4)
        if mine:
            lines.append(f"keypoints from frame {ref}: {sum(x[5] for x in mine)}/{len(mine)} correct")
    y = 22
    for s in lines:
        cv2.putText(out, s, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(out, s, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
        y += 24
    return out


def write_pictures(dirname, data, bundle, silhouettes, mask, pck, count=4):
    """Writes frame_%05d.jpg for chosen frames and overview.jpg; returns the paths."""
    import cv2
    os.makedirs(dirname, exist_ok=True)
    paths, tiles = [], []
    for t in choose_frames(data, count):
        img = draw_frame(read_frame(data, t), t, data, bundle, mask(t), pck)
        p = os.path.join(dirname, f"frame_{t:05d}.jpg")
        cv2.imwrite(p, img, [cv2.IMWRITE_JPEG_QUALITY, 90])
        paths.append(p)
        tiles.append(cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_AREA))
    if tiles:
        while len(tiles) % 2:
            tiles.append(np.zeros_like(tiles[0]))
        rows = [np.hstack(tiles[i:i + 2]) for i in range(0, len(tiles), 2)]
        p = os.path.join(dirname, "overview.jpg")
        cv2.imwrite(p, np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 90])
        paths.append(p)
    return paths
