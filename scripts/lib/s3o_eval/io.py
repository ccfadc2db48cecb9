"""Readers for the reconstruction bundle (../shared/BUNDLE.md) and for a data folder in the
layout of ../shared/data/davis/<seq> (plus the optional `groundtruth/` folder that
scripts/render_groundtruth writes; see scripts/lib/s3o_render/README.md).

numpy and json only, except mask images, read with cv2 (imported when first needed). Every
problem raises InputError with one sentence naming the file.
"""
import json
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .errors import InputError

IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp")
VIDEO_EXT = (".mp4", ".mov", ".avi", ".mkv")


def load_npy(path, dtype_kind=None, ndim=None, last=None, name=None):
    """np.load with a sentence naming the file when it is missing, unreadable or of the wrong
    kind (dtype_kind 'f' or 'i'), rank or trailing shape."""
    name = name or path
    if not os.path.isfile(path):
        raise InputError(f"{name} is missing.")
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as e:  # numpy raises ValueError, OSError, EOFError... for a bad file
        raise InputError(f"{name} is not a readable .npy file ({type(e).__name__}: {e}).")
    if dtype_kind and a.dtype.kind not in dtype_kind:
        raise InputError(f"{name} holds {a.dtype}, expected {'integers' if dtype_kind == 'iu' else 'floats'}.")
    if ndim is not None and a.ndim != ndim:
        raise InputError(f"{name} has shape {a.shape}, expected {ndim} dimensions.")
    if last is not None and tuple(a.shape[a.ndim - len(last):]) != tuple(last):
        raise InputError(f"{name} has shape {a.shape}, expected its last axes to be {tuple(last)}.")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise InputError(f"{name} holds non-finite values (NaN or inf).")
    return a


def load_json(path, name=None):
    name = name or path
    if not os.path.isfile(path):
        raise InputError(f"{name} is missing.")
    try:
        with open(path) as f:
            return json.load(f)
    except (ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{name} is not valid JSON ({e}).")


@dataclass
class Bundle:
    path: str
    posed_vertices: np.ndarray            # (T, N, 3) float64, camera space
    faces: np.ndarray                     # (F, 3) int64
    intrinsics: np.ndarray                # (T, 3, 3) float64
    meta: dict = field(default_factory=dict)
    bones: list = field(default_factory=list)
    bone_transforms: Optional[np.ndarray] = None   # (T, B, 4, 4) float64 when present
    canonical_vertices: Optional[np.ndarray] = None  # (N, 3) float64 when present

    @property
    def num_frames(self):
        return self.posed_vertices.shape[0]


def read_bundle(path, need_skeleton=False):
    """The arrays the evaluator needs from a bundle folder; InputError naming the file at fault."""
    if not os.path.isdir(path):
        raise InputError(f"bundle folder {path} does not exist.")
    j = lambda n: os.path.join(path, n)
    V = load_npy(j("posed_vertices.npy"), "f", 3, (3,))
    T, N = V.shape[:2]
    F = load_npy(j("faces.npy"), "iu", 2, (3,))
    if len(F) and (F.min() < 0 or F.max() >= N):
        raise InputError(f"{j('faces.npy')} has vertex indices outside [0, {N}) of posed_vertices.npy.")
    K = load_npy(j("intrinsics.npy"), "f")
    if K.shape == (3, 3):
        K = np.repeat(K[None], T, 0)
    if K.shape != (T, 3, 3):
        raise InputError(f"{j('intrinsics.npy')} has shape {K.shape}, expected ({T}, 3, 3) to match posed_vertices.npy.")
    if (K[:, 0, 0] <= 0).any() or (K[:, 1, 1] <= 0).any():
        raise InputError(f"{j('intrinsics.npy')} has focal lengths that are not positive.")
    meta = {}
    if os.path.exists(j("reconstruction.json")):
        meta = load_json(j("reconstruction.json"))
        if not isinstance(meta, dict):
            raise InputError(f"{j('reconstruction.json')} must hold a JSON object.")
    bones = meta.get("bones", []) or []
    G = None
    if os.path.exists(j("bone_transforms.npy")) and bones:
        G = load_npy(j("bone_transforms.npy"), "f", 4, (4, 4))
        if G.shape[:2] != (T, len(bones)):
            raise InputError(f"{j('bone_transforms.npy')} has shape {G.shape}, expected ({T}, {len(bones)}, 4, 4) "
                             f"for the {len(bones)} bones of reconstruction.json.")
        for b, bone in enumerate(bones):
            if not isinstance(bone, dict) or len(bone.get("head", [])) != 3 or len(bone.get("tail", [])) != 3:
                raise InputError(f"{j('reconstruction.json')}: bone {b} needs a 3-vector head and tail.")
        G = G.astype(np.float64)
    elif need_skeleton:
        raise InputError(f"{path} has no skeleton (bones in reconstruction.json and bone_transforms.npy).")
    C = None
    if os.path.exists(j("canonical_vertices.npy")):
        C = load_npy(j("canonical_vertices.npy"), "f", 2, (3,))
        if C.shape[0] != N:
            raise InputError(f"{j('canonical_vertices.npy')} has {C.shape[0]} vertices, posed_vertices.npy has {N}.")
        C = C.astype(np.float64)
    return Bundle(path, V.astype(np.float64), F.astype(np.int64), K.astype(np.float64), meta, bones, G, C)


@dataclass
class GroundTruth:
    intrinsics: np.ndarray                # (T, 3, 3)
    extrinsics: Optional[np.ndarray]      # (T, 4, 4) world -> camera (OpenCV axes)
    posed_vertices: np.ndarray            # (T, N, 3) camera space
    faces: np.ndarray                     # (F, 3)
    joints: Optional[np.ndarray] = None   # (T, J, 3) camera space
    skeleton: Optional[dict] = None       # skeleton.json
    keypoint_vertices: Optional[dict] = None


@dataclass
class Data:
    path: str
    mask_paths: list                      # T paths, in frame order
    size: tuple                           # (W, H)
    annotations: list                     # keypoints.json "annotations" (may be empty)
    meta: dict
    frames: Optional[str] = None          # frames/ folder or a video file, when present
    groundtruth: Optional[GroundTruth] = None

    @property
    def num_frames(self):
        return len(self.mask_paths)

    def mask_path(self, i):
        """The mask of frame i: masks/{i:05d}.png as the reference evaluator reads it, else the
        i-th mask in name order."""
        p = os.path.join(self.path, "masks", f"{i:05d}.png")
        return p if os.path.exists(p) else self.mask_paths[i]


def load_mask(path):
    """Boolean (H, W) mask: pixels > 127 are foreground (as the reference evaluator reads it)."""
    import cv2
    m = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise InputError(f"mask {path} is not a readable image.")
    return m > 127


def image_size(path):
    import cv2
    m = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if m is None:
        raise InputError(f"mask {path} is not a readable image.")
    return m.shape[1], m.shape[0]


def _check_annotations(ann, path, T):
    if not isinstance(ann, dict) or not isinstance(ann.get("annotations"), list):
        raise InputError(f"{path} must hold an object with an \"annotations\" list.")
    out = []
    nk = None
    for n, a in enumerate(ann["annotations"]):
        try:
            fr = int(a["frame"])
            xy = np.asarray(a["keypoints_xy"], np.float64)
            vis = np.asarray(a["visible"], bool)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{path}: annotation {n} needs \"frame\", \"keypoints_xy\" and \"visible\".")
        if xy.ndim != 2 or xy.shape[1] != 2 or vis.shape != (xy.shape[0],):
            raise InputError(f"{path}: annotation {n} needs K [x, y] pairs and K visibility flags.")
        if nk is not None and xy.shape[0] != nk:
            raise InputError(f"{path}: annotation {n} has {xy.shape[0]} keypoints, the first has {nk}.")
        nk = xy.shape[0]
        if not 0 <= fr < T:
            raise InputError(f"{path}: annotation {n} is of frame {fr}, the data has frames 0 to {T - 1}.")
        if not np.isfinite(xy[vis]).all():
            raise InputError(f"{path}: annotation {n} has non-finite coordinates for visible keypoints.")
        out.append({"frame": fr, "keypoints_xy": xy, "visible": vis})
    return out


def read_groundtruth(path, T):
    g = os.path.join(path, "groundtruth")
    j = lambda n: os.path.join(g, n)
    if not os.path.isdir(g) or not os.path.exists(j("posed_vertices.npy")):
        return None
    V = load_npy(j("posed_vertices.npy"), "f", 3, (3,))
    if V.shape[0] != T:
        raise InputError(f"{j('posed_vertices.npy')} has {V.shape[0]} frames, the data has {T} masks.")
    F = load_npy(j("faces.npy"), "iu", 2, (3,))
    if len(F) and (F.min() < 0 or F.max() >= V.shape[1]):
        raise InputError(f"{j('faces.npy')} has vertex indices outside [0, {V.shape[1]}).")
    K = load_npy(j("intrinsics.npy"), "f", 3, (3, 3))
    if K.shape[0] != T:
        raise InputError(f"{j('intrinsics.npy')} has {K.shape[0]} frames, the data has {T} masks.")
    E = None
    if os.path.exists(j("extrinsics.npy")):
        E = load_npy(j("extrinsics.npy"), "f", 3, (4, 4)).astype(np.float64)
    joints = skeleton = None
    if os.path.exists(j("joints.npy")):
        joints = load_npy(j("joints.npy"), "f", 3, (3,)).astype(np.float64)
        if joints.shape[0] != T:
            raise InputError(f"{j('joints.npy')} has {joints.shape[0]} frames, the data has {T} masks.")
        skeleton = load_json(j("skeleton.json")) if os.path.exists(j("skeleton.json")) else {}
    kv = load_json(j("keypoint_vertices.json")) if os.path.exists(j("keypoint_vertices.json")) else None
    return GroundTruth(K.astype(np.float64), E, V.astype(np.float64), F.astype(np.int64), joints, skeleton, kv)


def read_data(path, need_groundtruth=False):
    """A DAVIS-layout data folder: masks/, meta.json, keypoints.json, frames/ or a video, and
    groundtruth/ when rendered. InputError naming the file at fault."""
    if not os.path.isdir(path):
        raise InputError(f"data folder {path} does not exist.")
    mdir = os.path.join(path, "masks")
    if not os.path.isdir(mdir):
        raise InputError(f"data folder {path} has no masks/ folder.")
    names = sorted(n for n in os.listdir(mdir) if n.lower().endswith(IMAGE_EXT))
    if not names:
        raise InputError(f"{mdir} holds no mask images.")
    masks = [os.path.join(mdir, n) for n in names]
    size = image_size(masks[0])
    meta = load_json(os.path.join(path, "meta.json")) if os.path.exists(os.path.join(path, "meta.json")) else {}
    kp = os.path.join(path, "keypoints.json")
    ann = _check_annotations(load_json(kp), kp, len(masks)) if os.path.exists(kp) else []
    frames = None
    fdir = os.path.join(path, "frames")
    if os.path.isdir(fdir):
        frames = fdir
    else:
        vids = sorted(n for n in os.listdir(path) if n.lower().endswith(VIDEO_EXT))
        frames = os.path.join(path, vids[0]) if vids else None
    gt = read_groundtruth(path, len(masks))
    if need_groundtruth and gt is None:
        raise InputError(f"data folder {path} has no groundtruth/ folder with posed_vertices.npy.")
    return Data(path, masks, size, ann, meta, frames, gt)


def read_frame(data, i):
    """BGR uint8 image of frame i (from frames/ or the video), or None when absent."""
    import cv2
    if data.frames is None:
        return None
    if os.path.isdir(data.frames):
        names = sorted(n for n in os.listdir(data.frames) if n.lower().endswith(IMAGE_EXT))
        if i >= len(names):
            return None
        return cv2.imread(os.path.join(data.frames, names[i]), cv2.IMREAD_COLOR)
    cap = cv2.VideoCapture(data.frames)
    cap.set(cv2.CAP_PROP_POS_FRAMES, i)
    ok, img = cap.read()
    cap.release()
    return img if ok else None
