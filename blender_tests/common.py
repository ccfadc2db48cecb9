"""Shared pieces of the Blender tests: install the add-on into a temporary add-on folder, make a
small articulated bundle and a synthetic clip, and collect checks into an exit code.

Each test_*.py is a script run as
    blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_X.py
and imports this file from its own folder.
"""
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import traceback

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
ADDON_SRC = os.path.join(REPO, "addon")
OUTPUT = os.path.join(HERE, "output")  # for a person to look at; git-ignored
SYSTEM_PYTHON = "/usr/bin/python3"
SKIP = 0  # exit code of a skipped test (the message says why)


# --- checks ------------------------------------------------------------------------------------
class Checks:
    def __init__(self, name):
        self.name = name
        self.failures = []
        self.count = 0
        self.t0 = time.perf_counter()

    def check(self, cond, what):
        self.count += 1
        if not cond:
            self.failures.append(what)
            print(f"FAIL: {what}", flush=True)
        return bool(cond)

    def finish(self):
        dt = time.perf_counter() - self.t0
        if self.failures:
            print(f"{self.name}: {len(self.failures)} of {self.count} checks failed ({dt:.1f} s)")
            sys.stdout.flush()
            os._exit(1)
        if self.count == 0:
            print(f"{self.name}: no checks ran, which is a defect")
            os._exit(1)
        print(f"{self.name}: all {self.count} checks passed ({dt:.1f} s)")
        sys.stdout.flush()
        os._exit(0)


def run_test(name, body):
    """Run body(checks) and leave Blender with exit code 0 (passed), 1 (failed or crashed)."""
    checks = Checks(name)
    try:
        body(checks)
    except SystemExit:
        raise
    except BaseException:  # noqa: BLE001 - any crash is a failure with its traceback
        traceback.print_exc()
        checks.failures.append("crashed")
    try:
        forget_addon()
    except Exception:  # noqa: BLE001 - cleaning up must not hide the result
        traceback.print_exc()
    checks.finish()


def skip(name, why):
    print(f"SKIP {name}: {why}")
    sys.stdout.flush()
    os._exit(SKIP)


# --- the add-on --------------------------------------------------------------------------------
def native_so():
    """The built native module: $S3O_NATIVE_SO, $S3O_BUILD_DIR/python/, build/python/, or the
    copy scripts/setup put in addon/."""
    env = os.environ.get("S3O_NATIVE_SO")
    if env and os.path.exists(env):
        return env
    tag = __import__("sysconfig").get_config_var("EXT_SUFFIX") or ".so"
    build = os.environ.get("S3O_BUILD_DIR") or os.path.join(REPO, "build")
    for pattern in (os.path.join(build, "python", "s3o_native*" + tag),
                    os.path.join(REPO, "build", "python", "s3o_native*" + tag),
                    os.path.join(REPO, "build", "**", "s3o_native*" + tag),
                    os.path.join(ADDON_SRC, "s3o_native*" + tag)):
        found = sorted(glob.glob(pattern, recursive=True))
        if found:
            return found[0]
    return None


def install_addon(native="none", extra_files=None):
    """The add-on as package s3o in a fresh temporary add-on folder, enabled; returns the module.

    native: "none" (no native module, and none from sys.path), a path to a .so to link in, or
    "auto" (native_so()). extra_files: {name: bytes or str} written into the package.
    """
    import addon_utils
    forget_addon()
    root = tempfile.mkdtemp(prefix="s3o-addon-")
    pkg = os.path.join(root, "addons", "s3o")
    os.makedirs(pkg)
    for f in os.listdir(ADDON_SRC):
        src = os.path.join(ADDON_SRC, f)
        if f.endswith(".py") or f.endswith(".md"):
            os.symlink(src, os.path.join(pkg, f))
    if native == "auto":
        native = native_so()
        if native is None:
            raise RuntimeError("no native module built")
    if native not in ("none", None):
        os.symlink(os.path.abspath(native), os.path.join(pkg, os.path.basename(native)))
    os.environ["S3O_NATIVE_NO_PATH"] = "1"  # only what is in the package counts
    for name, data in (extra_files or {}).items():
        with open(os.path.join(pkg, name), "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
    sys.path.insert(0, os.path.join(root, "addons"))
    _installed.append(root)
    mod = addon_utils.enable("s3o", default_set=True, handle_error=lambda e: traceback.print_exc())
    if mod is None:
        raise RuntimeError("the add-on did not enable")
    return mod


_installed = []


def disable_addon():
    import addon_utils
    addon_utils.disable("s3o", default_set=True)


def forget_addon():
    """Disable the add-on and drop its modules and folder, so the next install starts afresh."""
    import addon_utils
    if getattr(sys.modules.get("s3o"), "__addon_enabled__", False):
        addon_utils.disable("s3o", default_set=True)
    for name in [n for n in sys.modules if n == "s3o" or n.startswith("s3o.")]:
        del sys.modules[name]
    while _installed:
        root = _installed.pop()
        p = os.path.join(root, "addons")
        if p in sys.path:
            sys.path.remove(p)
        shutil.rmtree(root, ignore_errors=True)


# --- a small articulated bundle ------------------------------------------------------------------
def _tube(a, b, radius, rings, sides):
    """Vertices and faces of a closed tube from a to b (capped)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis = b - a
    ln = np.linalg.norm(axis)
    d = axis / ln
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    verts = []
    for i in range(rings):
        c = a + axis * i / (rings - 1)
        for j in range(sides):
            ang = 2 * np.pi * j / sides
            verts.append(c + radius * (np.cos(ang) * u + np.sin(ang) * v))
    verts += [a - d * radius * 0.5, b + d * radius * 0.5]
    faces = []
    for i in range(rings - 1):
        for j in range(sides):
            p, q = i * sides + j, i * sides + (j + 1) % sides
            faces += [[p, q, q + sides], [p, q + sides, p + sides]]
    s0, s1 = rings * sides, rings * sides + 1
    for j in range(sides):
        faces.append([s0, (j + 1) % sides, j])
        last = (rings - 1) * sides
        faces.append([s1, last + j, last + (j + 1) % sides])
    return np.array(verts), np.array(faces)


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    x, y, z = axis
    c, s, C = np.cos(angle), np.sin(angle), 1 - np.cos(angle)
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def _about(head, r):
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = np.asarray(head) - r @ np.asarray(head)
    return m


def bundle_arrays(frames=24, chain=3, legs=1, rings=8, sides=10, image_size=(320, 240),
                  aspect=1.0, seed=0):
    """A creature in canonical space (OpenCV-like: y down): a body chain along x with `chain`
    connected bones and `legs` unconnected leg bones hanging from the root, each tube skinned by
    Gaussian weights (top 4), posed by rotating joints and seen by an orbiting camera.
    Returns dict of the bundle's arrays and its json."""
    rng = np.random.default_rng(seed)
    seg = 0.3
    bones = [{"name": "root", "parent": -1, "head": [0.0, 0.0, 0.0], "tail": [seg, 0.0, 0.0]}]
    for i in range(1, chain):
        bones.append({"name": f"spine_{i}", "parent": i - 1, "head": [seg * i, 0.0, 0.0],
                      "tail": [seg * (i + 1), 0.0, 0.0]})
    for k in range(legs):
        x = 0.1 + 0.1 * k
        z = 0.08 if k % 2 == 0 else -0.08
        bones.append({"name": f"leg_{k}", "parent": 0, "head": [x, 0.05, z],
                      "tail": [x, 0.4, z]})
    B = len(bones)
    v1, f1 = _tube([0, 0, 0], [seg * chain, 0, 0], 0.08, rings * chain, sides)
    parts_v, parts_f, off = [v1], [f1], len(v1)
    for b in bones[chain:]:
        v, f = _tube(b["head"], b["tail"], 0.035, rings, sides)
        parts_v.append(v)
        parts_f.append(f + off)
        off += len(v)
    X = np.concatenate(parts_v).astype(np.float32)
    F = np.concatenate(parts_f).astype(np.int32)
    N = len(X)
    # Gaussian weights on the distance to each bone segment, top 4, rows summing to 1.
    d = np.empty((N, B))
    for i, b in enumerate(bones):
        h, t = np.array(b["head"]), np.array(b["tail"])
        ab = t - h
        s = np.clip(((X - h) @ ab) / (ab @ ab), 0, 1)
        d[:, i] = np.linalg.norm(X - (h + s[:, None] * ab), axis=1)
    W = np.exp(-(d / 0.08) ** 2)
    order = np.argsort(-W, axis=1)
    W[np.arange(N)[:, None], order[:, 4:]] = 0
    W /= W.sum(1, keepdims=True)
    W = W.astype(np.float32)
    W /= W.sum(1, keepdims=True)
    T = frames
    G = np.zeros((T, B, 4, 4))
    phases = rng.uniform(0, 2 * np.pi, B)
    for t in range(T):
        s = 2 * np.pi * t / T
        cam = np.eye(4)
        cam[:3, :3] = _rot([0, 1, 0], 0.6 * np.sin(s)) @ _rot([1, 0, 0], 0.15)
        cam[:3, 3] = [-0.45 + 0.1 * np.sin(s), 0.05, 3.0 + 0.3 * np.cos(s)]
        local = [np.eye(4)]
        for i, b in enumerate(bones[1:], 1):
            ang = 0.5 * np.sin(s + phases[i])
            axis = [0, 0, 1] if i % 2 else [0, 0.6, 0.8]
            local.append(_about(b["head"], _rot(axis, ang)))
        C = [None] * B
        for i, b in enumerate(bones):
            C[i] = local[i] if b["parent"] < 0 else C[b["parent"]] @ local[i]
            G[t, i] = cam @ C[i]
    G = G.astype(np.float32)
    Xh = np.concatenate([X, np.ones((N, 1), np.float32)], 1).astype(np.float64)
    P = np.einsum("nb,tbij,nj->tni", W.astype(np.float64), G.astype(np.float64), Xh)[..., :3]
    w, h = image_size
    K = np.zeros((T, 3, 3))
    for t in range(T):
        fx = 520.0 + 30.0 * np.sin(2 * np.pi * t / T)
        K[t] = [[fx, 0, w / 2 + 9.0 + 3 * np.cos(t)], [0, fx / aspect, h / 2 - 6.0], [0, 0, 1]]
    meta = {"format": "s3o-bundle", "version": 1, "image_size": [w, h], "fps": 25.0,
            "frames": [f"{t:05d}.jpg" for t in range(T)], "bones": bones,
            "phases": {}, "settings": {"synthetic": True}}
    return {"meta": meta, "canonical_vertices": X, "faces": F, "skin_weights": W,
            "bone_transforms": G, "posed_vertices": P.astype(np.float32),
            "intrinsics": K.astype(np.float32)}


def write_bundle(path, arrays):
    os.makedirs(path, exist_ok=True)
    for k, v in arrays.items():
        if k == "meta":
            with open(os.path.join(path, "reconstruction.json"), "w") as f:
                json.dump(v, f, indent=1)
        else:
            np.save(os.path.join(path, k + ".npy"), v)
    return path


def make_bundle(path, **kw):
    return write_bundle(path, bundle_arrays(**kw))


def check_bundle_tool(path):
    """(ok, output) of ../shared/tools/check_bundle.py --strict-kinematic, or (None, why)."""
    tool = os.path.join(REPO, "..", "shared", "tools", "check_bundle.py")
    if not os.path.exists(tool):
        return None, "../shared/tools/check_bundle.py is absent"
    r = subprocess.run([SYSTEM_PYTHON, tool, path, "--strict-kinematic"], capture_output=True,
                       text=True)
    return r.returncode == 0, (r.stdout + r.stderr).strip()


# --- a synthetic clip ----------------------------------------------------------------------------
def make_clip(folder, frames=12, size=(160, 120), video=False):
    """A textured disc moving over a textured background: frames/ (or footage.avi) and masks/."""
    import cv2
    w, h = size
    rng = np.random.default_rng(1)
    # Textured (for the flow) and coloured (for a person looking at a screenshot).
    yy, xx = np.mgrid[0:h, 0:w]
    ramp = np.stack([90 + 100 * xx / w, 120 + 60 * yy / h, 200 - 100 * xx / w], -1)
    noise = cv2.GaussianBlur((rng.random((h, w, 3)) * 255).astype(np.uint8), (0, 0), 2)
    bg = np.clip(ramp + (noise.astype(float) - 128) * 1.5, 0, 255).astype(np.uint8)
    tex = cv2.GaussianBlur((rng.random((h, w, 3)) * 255).astype(np.uint8), (0, 0), 1.5)
    fdir, mdir = os.path.join(folder, "frames"), os.path.join(folder, "masks")
    os.makedirs(fdir, exist_ok=True)
    os.makedirs(mdir, exist_ok=True)
    writer = None
    if video:
        writer = cv2.VideoWriter(os.path.join(folder, "footage.avi"),
                                 cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (w, h))
    for t in range(frames):
        cx, cy = int(w * 0.3 + t * w * 0.4 / max(frames - 1, 1)), int(h * 0.5)
        mask = np.zeros((h, w), np.uint8)
        cv2.ellipse(mask, (cx, cy), (w // 6, h // 5), 10 * t, 0, 360, 255, -1)
        shift = np.roll(tex, t * 2, axis=1)
        img = np.where(mask[..., None] > 0, shift, bg)
        if writer is not None:
            writer.write(img)
        else:
            cv2.imwrite(os.path.join(fdir, f"{t:05d}.jpg"), img)
        cv2.imwrite(os.path.join(mdir, f"{t:05d}.png"), mask)
    if writer is not None:
        writer.release()
        os.rmdir(fdir)
        return os.path.join(folder, "footage.avi"), mdir
    return fdir, mdir


def tmpdir(prefix):
    d = tempfile.mkdtemp(prefix=prefix)
    return d


def rmtree(d):
    shutil.rmtree(d, ignore_errors=True)


def blender_cmd(*args, background=True):
    cmd = ["blender"]
    if background:
        cmd.append("-b")
    return cmd + ["--factory-startup", "--python-exit-code", "1"] + list(args)


# --- a pure-Python stand-in for s3o_native (the add-on's interface, not its work) ----------------
FAKE_NATIVE = r'''
"""Stand-in for s3o_native in tests: same functions, progress and cancel; writes a given bundle."""
import os, shutil, threading, time
PYTHON_VERSION = "{python}"
__version__ = "fake-1"
CALLS = []
class Error(Exception): pass
class InputError(Error): pass
class Cancelled(Error): pass
class CancelToken:
    def __init__(self): self._e = threading.Event()
    def cancel(self): self._e.set()
    @property
    def cancelled(self): return self._e.is_set()
def _work(phase, progress, cancel):
    fail = os.environ.get("S3O_FAKE_FAIL", "")
    if fail == phase + ":input":
        raise InputError(f"The masks do not fit the footage in the {{phase}} phase.")
    if fail == phase + ":internal":
        raise RuntimeError(f"Something broke inside the {{phase}} phase")
    steps, delay = int(os.environ.get("S3O_FAKE_STEPS", "5")), float(os.environ.get("S3O_FAKE_DELAY", "0.01"))
    for i in range(steps):
        if cancel is not None and cancel.cancelled:
            raise Cancelled("Cancelled.")
        time.sleep(delay)
        if progress is not None:
            progress(phase, (i + 1) / steps, f"step {{i + 1}} of {{steps}}")
def _check(footage, masks):
    for what, p in (("footage", footage), ("masks", masks)):
        if not os.path.exists(p):
            raise InputError(f"The {{what}} {{p}} does not exist.")
def preprocess(footage, masks, cache=None, working_size=480, subject_size=55, fps=None, flow="dis", threads=0, progress=None, cancel=None):
    _check(footage, masks)
    CALLS.append(("preprocess", dict(working_size=working_size, subject_size=subject_size, flow=flow, cache=cache)))
    _work("preprocess", progress, cancel)
    return {{"cache_entry": cache, "frames": len(os.listdir(masks)), "from_cache": False, "seconds": 0.0}}
def _bundle_phase(name):
    # As the native module: settings as **kwargs, unknown names refused.
    def fn(footage, masks, out, *, progress=None, cancel=None, **kwargs):
        unknown = set(kwargs) - {{"cache", "working_size", "subject_size", "fps", "flow", "threads", "mesh_vertices", "merge_threshold", "rest_prior", "texture", "limb_plane", "midline_plane", "laplacian", "near_by_image", "lift_hypotheses", "canonical_frame", "masks_from_box"}}
        if unknown:
            raise InputError(f"unknown setting {{sorted(unknown)}}")
        _check(footage, masks)
        CALLS.append((name, dict(out=out, mesh_vertices=kwargs.get("mesh_vertices", 2000),
                                 merge_threshold=kwargs.get("merge_threshold", 0.99),
                                 rest_prior=kwargs.get("rest_prior", 0.0),
                                 texture=kwargs.get("texture"), limb_plane=kwargs.get("limb_plane"),
                                 midline_plane=kwargs.get("midline_plane"),
                                 laplacian=kwargs.get("laplacian"),
                                 near_by_image=kwargs.get("near_by_image"),
                                 lift_hypotheses=kwargs.get("lift_hypotheses"),
                                 canonical_frame=kwargs.get("canonical_frame"),
                                 masks_from_box=kwargs.get("masks_from_box", False),
                                 subject_size=kwargs.get("subject_size"))))
        _work(name, progress, cancel)
        shutil.copytree(os.environ["S3O_FAKE_BUNDLE"], out, dirs_exist_ok=True)
        # as the library's summaries say which frame was lifted, among which side views
        chosen, views = kwargs.get("canonical_frame", 3), [2, 3, 4]
        said = {{"canonical_candidates": views}} if name == "coarse" else {{"coarse": {{"canonical_candidates": views}}}}
        return dict(said, bundle=out, seconds=0.0, canonical_frame=chosen)
    fn.__name__ = name
    fn.__doc__ = (name + "(footage: str, masks: Optional[str], out: str, *, progress: object = None, "
                  "cancel: object = None, **kwargs) -> object")
    return fn
coarse = _bundle_phase("coarse")
fine = _bundle_phase("fine")
def masks(footage, out, *, box, box_frame=0, working_size=480, flow="dis", dis_preset="medium", threads=0, strokes=None, progress=None, cancel=None):
    """Writes one mask per frame of a frame folder: the box, filled."""
    import cv2, numpy as np
    if not os.path.exists(footage):
        raise InputError(f"The footage {{footage}} does not exist.")
    names = sorted(n for n in os.listdir(footage) if n.lower().endswith((".jpg", ".png")))
    if not 0 <= box_frame < len(names):
        raise InputError(f"The box is on frame {{box_frame}} but the footage has {{len(names)}} frames.")
    CALLS.append(("masks", dict(out=out, box=list(box), box_frame=box_frame, strokes=strokes)))
    _work("masks", progress, cancel)
    h, w = cv2.imread(os.path.join(footage, names[0])).shape[:2]
    os.makedirs(out, exist_ok=True)
    for i in range(len(names)):
        m = np.zeros((h, w), np.uint8)
        x0, y0, x1, y1 = (int(round(v)) for v in box)
        m[y0:y1, x0:x1] = 255
        cv2.imwrite(os.path.join(out, f"{{i:05d}}.png"), m)
    return {{"masks": out, "frames": len(names), "seconds": 0.0}}
'''


def fake_native(python=None, phases=("preprocess", "coarse", "fine")):
    """Source of a stand-in s3o_native.py built "for" python (default: the running one)."""
    python = python or f"{sys.version_info.major}.{sys.version_info.minor}"
    src = FAKE_NATIVE.format(python=python)
    for p in ("coarse", "fine"):
        if p not in phases:
            src += f"\ndel {p}\n"
    return src


class RecordingLayout:
    """Stands in for bpy's UILayout when calling a panel's draw() headless: records labels,
    properties and operator buttons (with whether they are enabled and the values set on them)."""

    def __init__(self, log=None, parent=None):
        self.__dict__.update(log=log if log is not None else [], parent=parent, attrs={})

    def __getattr__(self, name):
        if name == "progress":
            raise AttributeError(name)
        if name in self.attrs:
            return self.attrs[name]

        def call(*args, **kw):
            child = RecordingLayout(self.log, self)
            if name == "label":
                self.log.append(("label", kw.get("text", ""), self))
            elif name == "prop":
                self.log.append(("prop", args[1] if len(args) > 1 else kw.get("property", ""), self))
            elif name == "operator":
                self.log.append(("operator", args[0] if args else kw.get("operator", ""), child))
                child.__dict__["parent"] = self
                child.__dict__["button_text"] = kw.get("text")
            return child
        return call

    def __setattr__(self, name, value):
        self.attrs[name] = value

    @property
    def is_enabled(self):
        node = self
        while node is not None:
            if node.attrs.get("enabled", True) is False:
                return False
            node = node.parent
        return True

    def text(self):
        return "\n".join(e[1] for e in self.log if e[0] == "label")

    def button_texts(self, idname):
        """The text= of an operator's buttons (None where the button shows its label)."""
        return [e[2].__dict__.get("button_text") for e in self.log
                if e[0] == "operator" and e[1] == idname]

    def buttons(self, idname):
        """[(properties set on the button, enabled)] for an operator's buttons."""
        return [(dict(e[2].attrs), e[2].parent.is_enabled) for e in self.log
                if e[0] == "operator" and e[1] == idname]


def draw_panel(cls, context):
    layout = RecordingLayout()
    holder = type("Holder", (), {})()
    holder.layout = layout
    cls.draw(holder, context)
    return layout
