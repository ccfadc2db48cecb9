"""Benchmark section: the coarse phase on every clip (issue 4): endpoints of the canonical
frame's 2D skeleton against what the subject shows there, the canonical frame chosen, the
canonical-frame silhouette IoU of the coarse fit, and the phase's wall time."""
import os
import shutil

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "coarse"
TITLE = "Coarse phase: 2D skeleton, canonical frame, coarse fit (issue 4)"
ORDER = 20

# What each subject shows in a side view: the endpoints a correct 2D skeleton has.
EXPECTED = {
    "dog": (6, "head, tail, 4 legs"),
    "goat": (6, "head, tail, 4 legs (one hidden under the fleece in most frames)"),
    "libby": (6, "head, tail, 4 legs (a foreleg tucked in many frames)"),
    "horsejump-high": (7, "head, tail, 4 legs, the rider's head"),
    "breakdance": (5, "head, 2 arms, 2 legs"),
    "horse-gallop": (6, "head, tail, 4 legs"),
    "creature-s1": (6, "head, tail, 4 legs"),
    "creature-s2": (6, "head, tail, 4 legs"),
}


def run(args):
    rows = []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        expected = EXPECTED.get(clip.name, (None, ""))
        if clip.problem:
            rows.append([clip.name, "—", "—", fmt(expected[0]), expected[1], "—", "—", "—", clip.problem])
            continue
        work = os.path.join(args.cache, "runs", clip.slug + "-coarse")
        shutil.rmtree(work, ignore_errors=True)
        cmd = [args.s3o, "coarse", "--footage", clip.footage, "--masks", clip.masks, "--out",
               os.path.join(work, "bundle"), "--cache", os.path.join(work, "cache"), "--threads",
               str(args.threads), "--json", "--quiet"]
        print(f"bench: {clip.name}: coarse phase", flush=True)
        m = pipeline.run_measured(cmd, os.path.join(work, "coarse.log"), args.timeout)
        if m.returncode != 0:
            rows.append([clip.name, "—", "—", fmt(expected[0]), expected[1], "—", "—", fmt(m.wall_s),
                         f"failed: {m.last_line}"])
            continue
        s = pipeline.closing_summary(os.path.join(work, "coarse.log"))
        shutil.rmtree(os.path.join(work, "cache"), ignore_errors=True)
        rows.append([clip.name, fmt(s.get("canonical_frame")), fmt(s.get("endpoints")), fmt(expected[0]),
                     expected[1], fmt(s.get("bones")), fmt(s.get("canonical_iou"), 3),
                     fmt(s.get("phases", {}).get("coarse_s")), "ok"])
    table = markdown(["clip", "canonical frame", "endpoints found", "endpoints shown (by eye)", "what the subject shows",
                      "bones", "canonical IoU", "coarse s", "status"], rows)
    return (f"`s3o coarse --threads {args.threads}` with a fresh cache per clip. Goals: the right limbs, "
            "canonical-frame IoU of the coarse fit 0.85 or more, under 60 s on two cores. \"coarse s\" "
            "is the phase alone (`phases.coarse_s` of the bundle; preprocessing apart). IoU: the posed "
            "coarse mesh's silhouette against the canonical frame's mask at the working resolution.\n\n"
            + table + "\n")
