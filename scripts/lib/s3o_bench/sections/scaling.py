"""Benchmark section: the cost per frame as a clip grows (issue 5). The built-in creature is
rendered once with 120 frames; the pipeline runs on its first 30, 60 and 120 frames."""
import os
import shutil

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "scaling"
TITLE = "Scaling: the cost per frame at 30, 60 and 120 frames of one clip (issue 5)"
ORDER = 15

LENGTHS = (30, 60, 120)
RENDER = ["--subject", "creature", "--seed", "1", "--frames", str(max(LENGTHS)), "--sweep", "90"]


def first_frames(clip, n, folder):
    """A clip folder holding links to the first n frames and masks of `clip`."""
    shutil.rmtree(folder, ignore_errors=True)
    for sub in ("frames", "masks"):
        src = os.path.join(clip.data_dir, sub)
        names = sorted(x for x in os.listdir(src) if not x.startswith("."))[:n]
        if len(names) < n:
            raise RuntimeError(f"{src} has {len(names)} files, fewer than {n}")
        os.makedirs(os.path.join(folder, sub))
        for x in names:
            os.symlink(os.path.join(src, x), os.path.join(folder, sub, x))
    return clipmod.Clip(f"{clip.name}-{n}", "folder", folder)


def run(args):
    clip = clipmod.ensure_rendered("creature-s1-120", RENDER, args.cache, args.rerender)
    if clip.problem:
        return f"Not measured: {clip.problem}\n"
    cli = pipeline.detect(args.s3o)
    rows = []
    for n in LENGTHS:
        part = first_frames(clip, n, os.path.join(args.cache, "runs", f"scaling-{n}", "clip"))
        print(f"bench: scaling: {n} frames", flush=True)
        run = pipeline.run_clip(part, args.s3o, cli, os.path.join(args.cache, "runs", f"scaling-{n}"), args.threads,
                                args.timeout)
        ph = run.phases
        fine = ph.get("fine_s")
        rows.append([fmt(n), run.status, fmt(ph.get("preprocess_s")), fmt(ph.get("coarse_s")), fmt(fine),
                     fmt(run.wall_s), fmt(fine / n if fine else None, 2),
                     fmt(run.wall_s / n if run.wall_s else None, 2), fmt(run.peak_mb, 0)])
    table = markdown(["frames", "status", "preprocess s", "coarse s", "fine s", "total s", "fine s per frame",
                      "total s per frame", "peak MB"], rows)
    return (f"`scripts/render_groundtruth {' '.join(RENDER)}` once, then `s3o reconstruct --threads {args.threads}` "
            f"with a fresh cache on the first 30, 60 and 120 frames (links into the rendered clip). The goal: the "
            f"cost per frame flat as clips grow. The fine phase (E-steps and M-steps) is where the frames cost; "
            f"the coarse phase fits a few chosen frames, so its share per frame falls.\n\n" + table + "\n")
