"""Benchmark section: the skeleton's granularity (issue 6). `s3o reconstruct` on dog,
horsejump-high and horse-gallop with the merge threshold t_o at 0.99, 0.95 and 0.90 (the paper's
Figure 7), and without the M-step: bones, joints, PCK-T, mIoU and F@2% of each, and per clip
whether the bone count falls as t_o falls."""
import json
import os

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown
from ._variant import run_evaluated

NAME = "granularity"
TITLE = "Skeleton granularity: the merge threshold t_o on three clips, and no M-step (issue 6)"
ORDER = 30

# Two real clips and the rendered one with a captured mesh (--clips replaces them).
CLIPS = ["dog", "horsejump-high", "horse-gallop"]
THRESHOLDS = [("t_o 0.99 (default)", "0.99"), ("t_o 0.95", "0.95"), ("t_o 0.90", "0.90")]
SETTINGS = ([(label, ["--merge-threshold", t]) for label, t in THRESHOLDS]
            + [("no M-step", ["--no-skeleton-update"])])


def falls(counts):
    """Whether the bone counts of t_o 0.99, 0.95, 0.90 (in that order) fall at every step:
    "yes", "no" or "—" when one is missing."""
    if len(counts) != len(THRESHOLDS) or any(c is None for c in counts):
        return "—"
    return "yes" if all(a > b for a, b in zip(counts, counts[1:])) else "no"


def clip_rows(args, clip, cli):
    """The rows of one clip (one per setting) and its bone counts at the thresholds."""
    rows, counts = [], []
    for label, extra in SETTINGS:
        print(f"bench: granularity: {clip.name}, {label}", flush=True)
        slug = label.split(" (")[0].replace(" ", "-")
        run, ev, status = run_evaluated(args, clip, cli,
                                        os.path.join(args.cache, "runs", f"granularity-{clip.slug}-{slug}"), extra)
        bones, joints = None, None
        if run.bundle:
            meta = json.load(open(os.path.join(run.bundle, "reconstruction.json")))
            bones = len(meta.get("bones", []))
            joints = len({tuple(round(x, 6) for x in b["head"]) for b in meta.get("bones", [])})
        if extra[0] == "--merge-threshold":
            counts.append(bones)
        rows.append([clip.name, label, " ".join(extra), status, fmt(bones), fmt(joints), fmt(ev.get("PCK-T")),
                     fmt(ev.get("mIoU"), 3), fmt(ev.get("F@2%")), fmt(run.wall_s)])
    return rows, counts


def run(args):
    cli = pipeline.detect(args.s3o)
    rows, verdicts = [], []
    for clip in clipmod.resolve(args.clips or CLIPS, args.cache, args.rerender):
        if clip.problem:
            verdicts.append([clip.name, "—", clip.problem])
            continue
        r, counts = clip_rows(args, clip, cli)
        rows += r
        verdicts.append([clip.name, " / ".join(fmt(c) for c in counts), falls(counts)])
    table = markdown(["clip", "setting", "arguments", "status", "bones", "joints (distinct heads)", "PCK-T",
                      "mIoU", "F@2%", "total s"], rows)
    summary = markdown(["clip", "bones at t_o 0.99 / 0.95 / 0.90", "falls at every step"], verdicts)
    return (f"`s3o reconstruct --threads {args.threads}` with a fresh cache per run, evaluated by "
            "`scripts/evaluate`. The bone count must fall as t_o falls; the learned skeleton must not make "
            "PCK-T and mIoU worse than no M-step.\n\n" + table + "\n\n" + summary + "\n")
