"""Writing a rendered clip's ground truth (numpy only; runs inside Blender's Python).

Masks and keypoint visibility come from the true posed mesh through the true camera, with the
project's rasteriser (s3o_eval.raster: pixel centres at +0.5), so they agree exactly with the
geometry in groundtruth/. Layout: scripts/lib/s3o_render/README.md.
"""
import json
import os

import numpy as np

from s3o_eval.raster import project, rasterize

from .pngio import write_png

VISIBILITY_TOLERANCE = 0.01   # of the mesh's bounding-box diagonal, for the depth test


def keypoint_annotation(Vc, F, K, ids, W, H, depth):
    """Pixel positions (K, 2) of the keypoint vertices and their visibility: inside the frame,
    in front of the camera, and not behind the nearest surface at their pixel (depth test)."""
    xy, z = project(Vc[ids], K)
    inside = (xy[:, 0] >= 0) & (xy[:, 0] < W) & (xy[:, 1] >= 0) & (xy[:, 1] < H) & (Vc[ids, 2] > 1e-6)
    px = np.clip(np.floor(xy[:, 0]).astype(int), 0, W - 1)
    py = np.clip(np.floor(xy[:, 1]).astype(int), 0, H - 1)
    diag = float(np.linalg.norm(Vc.max(0) - Vc.min(0)))
    visible = inside & (depth[py, px] >= z - VISIBILITY_TOLERANCE * diag)
    return xy, visible


def write(out, K, E, V, F, kp_names, kp_ids, fps, meta, keypoint_every=1, joints=None, skeleton=None,
          extras=None, log=print):
    """K (T, 3, 3), E (T, 4, 4) world -> OpenCV camera, V (T, N, 3) camera space, F (F, 3);
    joints (T, J, 3) camera space and skeleton (dict) for an articulated subject; extras: more
    arrays for groundtruth/ (name -> array). meta: fields for meta.json beyond DAVIS's."""
    T = len(V)
    W, H = meta["resolution"]
    os.makedirs(os.path.join(out, "masks"), exist_ok=True)
    gdir = os.path.join(out, "groundtruth")
    os.makedirs(gdir, exist_ok=True)
    annotations = []
    ids = np.asarray(kp_ids, np.int64)
    for t in range(T):
        fid, _, depth = rasterize(V[t], F, K[t], W, H)
        write_png(os.path.join(out, "masks", f"{t:05d}.png"), np.where(fid >= 0, 255, 0).astype(np.uint8))
        if t % keypoint_every == 0:
            xy, vis = keypoint_annotation(V[t], F, K[t], ids, W, H, depth)
            annotations.append({"frame": t, "keypoints_xy": [[float(x), float(y)] for x, y in xy],
                                "visible": [bool(v) for v in vis]})
        if log and (t % 20 == 0 or t == T - 1):
            log(f"ground truth {t + 1}/{T}")
    with open(os.path.join(out, "keypoints.json"), "w") as f:
        json.dump({"annotations": annotations}, f)
    np.save(os.path.join(gdir, "intrinsics.npy"), np.asarray(K, np.float32))
    np.save(os.path.join(gdir, "extrinsics.npy"), np.asarray(E, np.float32))
    np.save(os.path.join(gdir, "posed_vertices.npy"), np.asarray(V, np.float32))
    np.save(os.path.join(gdir, "faces.npy"), np.asarray(F, np.int32))
    with open(os.path.join(gdir, "keypoint_vertices.json"), "w") as f:
        json.dump({"names": list(kp_names), "vertex_ids": [int(i) for i in ids]}, f, indent=1)
    if joints is not None:
        np.save(os.path.join(gdir, "joints.npy"), np.asarray(joints, np.float32))
        with open(os.path.join(gdir, "skeleton.json"), "w") as f:
            json.dump(skeleton, f, indent=1)
    for name, arr in (extras or {}).items():
        np.save(os.path.join(gdir, f"{name}.npy"), arr)
    m = {"sequence": os.path.basename(os.path.normpath(out)), "frames": T, "resolution": [W, H],
         "keypoint_frames": len(annotations), "fps": fps}
    m.update(meta)
    with open(os.path.join(out, "meta.json"), "w") as f:
        json.dump(m, f, indent=1)
