"""How long rendering ground-truth footage takes (the issue asks under two minutes for 60
frames at 480p)."""
import json
import os
import shutil
import sys

from .. import clips as clipmod
from ..pipeline import run_measured
from ..table import fmt, markdown

NAME = "rendering"
TITLE = "Rendering ground-truth footage (scripts/render_groundtruth)"
ORDER = 30


def run(args):
    rows = []
    names = [n for n in args.clip_names if n in clipmod.RENDERED]
    for clip in clipmod.resolve(names, args.cache, args.rerender):
        r = clip.render
        if clip.problem:
            rows.append([clip.name, "—", "—", "—", "—", "—", "—", clip.problem])
            continue
        meta = json.load(open(os.path.join(clip.data_dir, "meta.json")))
        rows.append([clip.name, meta["frames"], "x".join(map(str, meta["resolution"])), fmt(r.get("sweep_degrees"), 0),
                     fmt(r.get("frames_seconds")), fmt(r.get("wall_seconds")), fmt(r.get("measured_peak_mb"), 0),
                     (f"reused from the cache (rendered {r.get('rendered_on', 'earlier')})" if r.get("reused")
                      else "rendered now")])
    # a fresh measurement every time: 60 frames of the default creature at 854x480
    out = os.path.join(args.cache, "fresh-render")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, os.path.join(args.repo, "scripts", "render_groundtruth"), "--subject", "creature",
           "--frames", "60", "--sweep", "90", "--out", out]
    m = run_measured(cmd, os.path.join(args.cache, "fresh-render.log"))
    fresh = "failed: " + m.last_line
    if m.returncode == 0:
        meta = json.load(open(os.path.join(out, "meta.json")))
        fs = meta["render"]["frames_seconds"]
        fresh = (f"{m.wall_s:.1f} s wall for the whole command ({fs:.1f} s rendering frames, "
                 f"{60 / max(fs, 1e-9):.1f} frames/s; the rest is Blender's start, building the creature and "
                 f"writing masks and ground truth), peak memory {m.peak_mb:.0f} MB; the target is under 120 s")
        shutil.rmtree(out, ignore_errors=True)
    table = markdown(["clip", "frames", "size", "sweep °", "render frames s", "command wall s", "peak MB", "note"], rows)
    return f"""Fresh: `scripts/render_groundtruth --subject creature --frames 60 --sweep 90 --out DIR` (854x480,
Workbench, 5 AA samples): {fresh}.

The benchmark's rendered clips:

{table}

Workbench renders in `blender -b` here without a display (no Xvfb needed; the EGL messages it
prints are harmless). Measured once on a plain 64x32 UV sphere at 854x480: Workbench 0.34 s per
frame bare and 0.32 s under `xvfb-run -a`; EEVEE (`--engine eevee`, 4 samples) 2.0 s bare and
1.8 s under Xvfb. So Workbench is the default, and the launcher uses Xvfb only when Blender fails
without a display (or with `S3O_RENDER_XVFB=1`)."""
