"""The cache beside the .blend: which phases have run on which input with which settings.

Layout of a cache folder (by default `s3o_cache/` next to the .blend):
    native/                     handed to the native phases as `cache` (their own entries)
    runs/<phase>-<key>/         the bundle a phase wrote (`out`), plus s3o_done.json
The key hashes the input files (paths, sizes, modification times), the settings up to that phase
and the native module's version, so a phase already run is found again after Blender restarts,
and editing the footage or a setting runs it anew.
"""
import hashlib
import json
import os
import tempfile

DONE_FILE = "s3o_done.json"


def default_root(blend_path="", override=""):
    """Cache folder: the override, else s3o_cache beside the saved .blend, else the user cache."""
    if override:
        return os.path.abspath(os.path.expanduser(override))
    if blend_path:
        return os.path.join(os.path.dirname(os.path.abspath(blend_path)), "s3o_cache")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "s3o")


def input_signature(path):
    """What identifies an input: its path and, per file, name, size and modification time."""
    path = os.path.abspath(path)
    if os.path.isdir(path):
        rows = []
        for name in sorted(os.listdir(path)):
            p = os.path.join(path, name)
            if os.path.isfile(p):
                st = os.stat(p)
                rows.append([name, st.st_size, st.st_mtime_ns])
        return [path, rows]
    if os.path.isfile(path):
        st = os.stat(path)
        return [path, st.st_size, st.st_mtime_ns]
    return [path, None]


def run_key(phase, footage, masks, settings, version, masks_signature=None):
    """masks_signature stands for the masks when they are made by an earlier step of the
    same job (from a box), so the key is known before they exist."""
    masks_sig = masks_signature if masks_signature is not None else input_signature(masks)
    blob = json.dumps({"phase": phase, "footage": input_signature(footage),
                       "masks": masks_sig, "settings": settings,
                       "native": version}, sort_keys=True, default=str)
    return hashlib.sha1(blob.encode("utf-8")).hexdigest()[:16]


def run_dir(root, phase, key):
    return os.path.join(root, "runs", f"{phase}-{key}")


def native_dir(root):
    return os.path.join(root, "native")


def load_done(folder, need_bundle):
    """The recorded result of a finished phase in folder, or None when it is not (fully) there."""
    try:
        with open(os.path.join(folder, DONE_FILE), encoding="utf-8") as f:
            info = json.load(f)
    except (OSError, ValueError):
        return None
    if need_bundle and not os.path.exists(os.path.join(folder, "reconstruction.json")):
        return None
    info["from_cache"] = True
    return info


def mark_done(folder, info):
    """Record a finished phase (written to a temporary file and renamed, so never half there)."""
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".done-", suffix=".json")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump(jsonable(info), f, indent=1, sort_keys=True)
    os.replace(tmp, os.path.join(folder, DONE_FILE))


def jsonable(x):
    """x with numpy arrays and other odd values turned into what json writes."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    if hasattr(x, "tolist") and getattr(x, "size", 2) <= 16:
        return x.tolist()
    if hasattr(x, "shape"):
        return f"<array {tuple(x.shape)}>"
    return str(x)
