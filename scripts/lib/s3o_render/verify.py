"""Checks that a rendered clip folder holds every file of the layout (README.md) with shapes that
agree. numpy and json only; used by the launcher after Blender returns and by the tests."""
import json
import os

import numpy as np

IMAGE_EXT = (".png", ".jpg")


def problems(path):
    """A list of sentences, empty when the folder is complete and consistent."""
    out = []
    j = lambda *p: os.path.join(path, *p)

    def need(*p):
        if not os.path.exists(j(*p)):
            out.append(f"{os.path.join(*p)} is missing")
            return False
        return True

    for p in [("meta.json",), ("keypoints.json",), ("masks",), ("groundtruth", "intrinsics.npy"),
              ("groundtruth", "extrinsics.npy"), ("groundtruth", "posed_vertices.npy"),
              ("groundtruth", "faces.npy"), ("groundtruth", "keypoint_vertices.json")]:
        need(*p)
    if out:
        return out
    meta = json.load(open(j("meta.json")))
    T = int(meta.get("frames", -1))
    W, H = meta.get("resolution", [0, 0])
    if "fps" not in meta:
        out.append("meta.json has no fps")
    masks = sorted(n for n in os.listdir(j("masks")) if n.endswith(".png"))
    if len(masks) != T:
        out.append(f"masks/ holds {len(masks)} images, meta.json says {T} frames")
    if os.path.isdir(j("frames")):
        frames = sorted(n for n in os.listdir(j("frames")) if n.endswith(IMAGE_EXT))
        if len(frames) != T:
            out.append(f"frames/ holds {len(frames)} images, meta.json says {T} frames")
    elif not os.path.exists(j("video.mp4")):
        out.append("neither frames/ nor video.mp4 is there")
    K = np.load(j("groundtruth", "intrinsics.npy"))
    E = np.load(j("groundtruth", "extrinsics.npy"))
    V = np.load(j("groundtruth", "posed_vertices.npy"))
    F = np.load(j("groundtruth", "faces.npy"))
    for name, a, dt, shape in [("intrinsics", K, np.float32, (T, 3, 3)), ("extrinsics", E, np.float32, (T, 4, 4)),
                               ("posed_vertices", V, np.float32, (T, None, 3)), ("faces", F, np.int32, (None, 3))]:
        if a.dtype != dt:
            out.append(f"groundtruth/{name}.npy is {a.dtype}, expected {np.dtype(dt).name}")
        if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
            out.append(f"groundtruth/{name}.npy has shape {a.shape}, expected {shape}")
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            out.append(f"groundtruth/{name}.npy holds non-finite values")
    if out:
        return out
    if len(F) and (F.min() < 0 or F.max() >= V.shape[1]):
        out.append("groundtruth/faces.npy indexes vertices that do not exist")
    kv = json.load(open(j("groundtruth", "keypoint_vertices.json")))
    ann = json.load(open(j("keypoints.json"))).get("annotations", [])
    if not ann:
        out.append("keypoints.json has no annotations")
    for a in ann:
        if len(a["keypoints_xy"]) != len(kv["vertex_ids"]) or len(a["visible"]) != len(kv["vertex_ids"]):
            out.append(f"keypoints.json frame {a['frame']} has {len(a['keypoints_xy'])} keypoints, "
                       f"keypoint_vertices.json names {len(kv['vertex_ids'])}")
            break
    if os.path.exists(j("groundtruth", "joints.npy")):
        Jn = np.load(j("groundtruth", "joints.npy"))
        if not need("groundtruth", "skeleton.json"):
            return out
        sk = json.load(open(j("groundtruth", "skeleton.json")))
        if Jn.dtype != np.float32 or Jn.shape != (T, len(sk["joints"]), 3):
            out.append(f"groundtruth/joints.npy is {Jn.dtype} {Jn.shape}, expected float32 ({T}, {len(sk['joints'])}, 3)")
        if len(sk.get("parents", [])) != len(sk["joints"]) or len(sk.get("rest_positions", [])) != len(sk["joints"]):
            out.append("groundtruth/skeleton.json needs one parent and one rest position per joint")
    return out
