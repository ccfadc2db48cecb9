"""The clips the benchmark runs on: DAVIS sequences from ../shared/data, and clips rendered by
scripts/render_groundtruth into a cache folder outside the repository (reused when present and
complete, keyed by the render settings and the renderer's source)."""
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Optional

from .pipeline import run_measured

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SHARED = os.path.normpath(os.path.join(REPO, "..", "shared", "data"))

# name -> scripts/render_groundtruth arguments (without --out)
RENDERED = {
    "horse-gallop": ["--subject", os.path.join(SHARED, "meshseq", "horse-gallop.npz"), "--frames", "48", "--sweep", "90"],
    "creature-s1": ["--subject", "creature", "--seed", "1", "--frames", "60", "--sweep", "90"],
    "creature-s2": ["--subject", "creature", "--seed", "2", "--frames", "60", "--sweep", "180"],
}


_RENDERED_THIS_RUN = set()


@dataclass
class Clip:
    name: str
    kind: str                      # "davis", "rendered" or "folder"
    data_dir: Optional[str]        # DAVIS-layout folder (None until rendered)
    render_args: list = field(default_factory=list)
    render: dict = field(default_factory=dict)   # how the rendered clip came to be
    problem: Optional[str] = None  # why the clip is not usable

    @property
    def slug(self):
        """The name as a safe folder name."""
        return "".join(c if c.isalnum() or c in "-_." else "_" for c in self.name) or "clip"

    @property
    def footage(self):
        d = self.data_dir
        if os.path.isdir(os.path.join(d, "frames")):
            return os.path.join(d, "frames")
        return os.path.join(d, "video.mp4")

    @property
    def masks(self):
        return os.path.join(self.data_dir, "masks")

    @property
    def frames(self):
        try:
            return len([n for n in os.listdir(self.masks) if n.endswith(".png")])
        except OSError:
            return None


def default_names():
    names = []
    davis = os.path.join(SHARED, "davis")
    if os.path.isdir(davis):
        names += sorted(n for n in os.listdir(davis) if os.path.isdir(os.path.join(davis, n)))
    return names + list(RENDERED)


def render_key(args):
    """Short hash of the render settings and the renderer's source files."""
    h = hashlib.sha1(json.dumps(args).encode())
    lib = os.path.join(REPO, "scripts", "lib")
    srcs = sorted(os.path.join(lib, "s3o_render", n) for n in os.listdir(os.path.join(lib, "s3o_render"))
                  if n.endswith(".py"))
    for p in srcs + [os.path.join(lib, "s3o_eval", "raster.py")]:
        h.update(open(p, "rb").read())
    return h.hexdigest()[:10]


def resolve(names, cache, rerender=False, log=print):
    """Clips for the given names (known names or data-folder paths); rendered ones are rendered
    into cache/clips when missing."""
    out = []
    for n in names:
        if n in RENDERED:
            out.append(ensure_rendered(n, RENDERED[n], cache, rerender, log))
        elif os.sep not in n and os.path.isdir(os.path.join(SHARED, "davis", n)):
            out.append(Clip(n, "davis", os.path.join(SHARED, "davis", n)))
        elif os.path.isdir(n) and os.path.isdir(os.path.join(n, "masks")):
            out.append(Clip(os.path.basename(os.path.normpath(n)), "folder", os.path.abspath(n)))
        else:
            out.append(Clip(n, "davis", None, problem=f"no clip named {n} (and ../shared/data/davis/{n} is absent)"))
    return out


def ensure_rendered(name, args, cache, rerender=False, log=print):
    from s3o_render import verify
    if "--subject" in args and args[args.index("--subject") + 1] != "creature" \
            and not os.path.exists(args[args.index("--subject") + 1]):
        return Clip(name, "rendered", None, args, problem=f"{args[args.index('--subject') + 1]} is absent")
    folder = os.path.join(cache, "clips", f"{name}-{render_key(args)}")
    clip = Clip(name, "rendered", folder, args)
    record = folder + ".bench.json"        # how the benchmark measured this render
    fresh = rerender and folder not in _RENDERED_THIS_RUN   # --rerender: once per run, not per section
    if os.path.isdir(folder) and not fresh and not verify.problems(folder):
        meta = json.load(open(os.path.join(folder, "meta.json")))
        measured = json.load(open(record)) if os.path.exists(record) else {}
        clip.render = {"reused": True, **meta.get("render", {}), **measured}
        return clip
    log(f"bench: rendering {name} into {folder}")
    cmd = [sys.executable, os.path.join(REPO, "scripts", "render_groundtruth")] + args + ["--out", folder]
    os.makedirs(os.path.join(cache, "clips"), exist_ok=True)
    r = run_measured(cmd, os.path.join(cache, "clips", f"{name}.render.log"))
    if r.returncode != 0:
        clip.problem = f"rendering failed (exit {r.returncode}): {r.last_line}"
        clip.data_dir = None
        return clip
    meta = json.load(open(os.path.join(folder, "meta.json")))
    measured = {"measured_wall_s": round(r.wall_s, 2), "measured_peak_mb": round(r.peak_mb, 1),
                "rendered_on": time.strftime("%Y-%m-%d %H:%M")}
    with open(record, "w") as f:
        json.dump(measured, f)
    _RENDERED_THIS_RUN.add(folder)
    clip.render = {"reused": False, **meta.get("render", {}), **measured}
    return clip
