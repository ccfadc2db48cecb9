"""Reading a reconstruction bundle (../shared/BUNDLE.md) with numpy and json only.

The rig is built from this, so rigs can be built without the native module.
"""
import json
import os
from dataclasses import dataclass, field

import numpy as np

FILES = ("reconstruction.json", "canonical_vertices.npy", "faces.npy", "skin_weights.npy",
         "bone_transforms.npy", "posed_vertices.npy", "intrinsics.npy")


class BundleError(Exception):
    """The bundle is missing or does not follow the contract; the message is one sentence."""


@dataclass
class Bundle:
    path: str
    meta: dict
    vertices: np.ndarray      # (N, 3) float64, canonical space
    faces: np.ndarray         # (F, 3) int64
    weights: np.ndarray       # (N, B) float64
    transforms: np.ndarray    # (T, B, 4, 4) float64, canonical to OpenCV camera space
    intrinsics: np.ndarray    # (T, 3, 3) float64, original pixels
    bones: list = field(default_factory=list)  # dicts: name, parent, head, tail

    @property
    def frame_count(self):
        return self.transforms.shape[0]

    @property
    def bone_count(self):
        return self.weights.shape[1]

    @property
    def root(self):
        return next(i for i, b in enumerate(self.bones) if b["parent"] == -1)

    @property
    def parents(self):
        return [int(b["parent"]) for b in self.bones]

    @property
    def image_size(self):
        w, h = self.meta.get("image_size", (0, 0))
        return int(w), int(h)

    @property
    def fps(self):
        fps = self.meta.get("fps")
        return float(fps) if fps else None

    @property
    def extent(self):
        """Largest side of the rest shape's bounding box (1 for an empty shape)."""
        if not len(self.vertices):
            return 1.0
        e = float(np.ptp(self.vertices, axis=0).max())
        return e if e > 0 else 1.0

    def posed_vertices(self):
        """(T, N, 3) float32, memory-mapped: the camera-space vertices of every frame."""
        return np.load(os.path.join(self.path, "posed_vertices.npy"), mmap_mode="r")


def _load(path, name, ndim, last=None):
    try:
        a = np.load(os.path.join(path, name), allow_pickle=False)
    except (OSError, ValueError) as e:
        raise BundleError(f"The bundle file {name} in {path} could not be read ({e}).") from None
    if a.ndim != ndim or (last is not None and tuple(a.shape[-len(last):]) != last):
        want = "(" + ", ".join(["..."] * (ndim - len(last or ())) + [str(x) for x in (last or ())]) + ")"
        raise BundleError(f"The bundle file {name} in {path} has shape {a.shape}, expected {want}.")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise BundleError(f"The bundle file {name} in {path} holds non-finite values.")
    return a


def read_bundle(path):
    """Bundle at folder path; raises BundleError with one sentence when it breaks the contract."""
    path = os.path.abspath(os.path.expanduser(str(path)))
    if not os.path.isdir(path):
        raise BundleError(f"The bundle folder {path} does not exist.")
    missing = [n for n in FILES if not os.path.exists(os.path.join(path, n))]
    if missing:
        raise BundleError(f"The bundle folder {path} lacks {', '.join(missing)}.")
    try:
        with open(os.path.join(path, "reconstruction.json"), encoding="utf-8") as f:
            meta = json.load(f)
    except (OSError, ValueError) as e:
        raise BundleError(f"reconstruction.json in {path} could not be read ({e}).") from None
    if not isinstance(meta, dict) or meta.get("format") != "s3o-bundle":
        raise BundleError(f"reconstruction.json in {path} is not an s3o-bundle.")
    x = _load(path, "canonical_vertices.npy", 2, (3,)).astype(np.float64)
    faces = _load(path, "faces.npy", 2, (3,)).astype(np.int64)
    w = _load(path, "skin_weights.npy", 2).astype(np.float64)
    g = _load(path, "bone_transforms.npy", 4, (4, 4)).astype(np.float64)
    k = _load(path, "intrinsics.npy", 3, (3, 3)).astype(np.float64)
    n, t = x.shape[0], g.shape[0]
    if len(faces) and (faces.min() < 0 or faces.max() >= n):
        raise BundleError(f"faces.npy in {path} refers to vertices outside 0..{n - 1}.")
    if w.shape[0] != n:
        raise BundleError(f"skin_weights.npy in {path} has {w.shape[0]} rows for {n} vertices.")
    b = w.shape[1]
    if g.shape[1] != b:
        raise BundleError(f"bone_transforms.npy in {path} has {g.shape[1]} bones, skin_weights {b}.")
    if k.shape[0] != t or t == 0:
        raise BundleError(f"intrinsics.npy in {path} has {k.shape[0]} frames, bone_transforms {t}.")
    bones = meta.get("bones")
    if not isinstance(bones, list) or len(bones) != b:
        raise BundleError(f"reconstruction.json in {path} lists {len(bones or [])} bones, "
                          f"skin_weights.npy has {b}.")
    clean = []
    for i, bone in enumerate(bones):
        try:
            item = {"name": str(bone["name"]), "parent": int(bone["parent"]),
                    "head": [float(v) for v in bone["head"]], "tail": [float(v) for v in bone["tail"]]}
        except (KeyError, TypeError, ValueError):
            raise BundleError(f"Bone {i} in reconstruction.json in {path} lacks name, parent, "
                              f"head or tail.") from None
        if len(item["head"]) != 3 or len(item["tail"]) != 3:
            raise BundleError(f"Bone {i} in reconstruction.json in {path} needs 3D head and tail.")
        if item["parent"] != -1 and not 0 <= item["parent"] < i:
            raise BundleError(f"Bone {i} in reconstruction.json in {path} has parent "
                              f"{item['parent']}, which does not come before it.")
        clean.append(item)
    if sum(1 for bone in clean if bone["parent"] == -1) != 1:
        raise BundleError(f"The skeleton in {path} must have exactly one root bone.")
    if len({bone["name"] for bone in clean}) != b:
        raise BundleError(f"Bone names in {path} are not unique.")
    frames = meta.get("frames")
    if frames is not None and len(frames) != t:
        raise BundleError(f"reconstruction.json in {path} lists {len(frames)} frames, "
                          f"the arrays have {t}.")
    return Bundle(path=path, meta=meta, vertices=x, faces=faces, weights=w, transforms=g,
                  intrinsics=k, bones=clean)


def is_bundle(path):
    """True when path is a folder holding every file of a bundle (without reading them)."""
    return bool(path) and all(os.path.exists(os.path.join(path, n)) for n in FILES)
