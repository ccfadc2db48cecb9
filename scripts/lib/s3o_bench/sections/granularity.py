"""Benchmark section: the skeleton's granularity (issue 6). `s3o reconstruct` on dog with the
merge threshold t_o at 0.99, 0.95 and 0.90 (the paper's Figure 7), and without the M-step:
bones, joints, PCK-T and mIoU of each."""
import json
import os

from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "granularity"
TITLE = "Skeleton granularity: the merge threshold t_o on dog, and no M-step (issue 6)"
ORDER = 30

CLIP = "dog"
SETTINGS = [("t_o 0.99", ["--merge-threshold", "0.99"]), ("t_o 0.95 (default)", ["--merge-threshold", "0.95"]),
            ("t_o 0.90", ["--merge-threshold", "0.90"]), ("no M-step", ["--no-skeleton-update"])]


def run(args):
    clip = clipmod.resolve([CLIP], args.cache)[0]
    if clip.problem:
        return f"Not measured: {clip.problem}\n"
    cli = pipeline.detect(args.s3o)
    rows = []
    for label, extra in SETTINGS:
        print(f"bench: granularity: {CLIP}, {label}", flush=True)
        slug = label.split(" (")[0].replace(" ", "-")
        run = pipeline.run_clip(clip, args.s3o, cli, os.path.join(args.cache, "runs", f"granularity-{slug}"),
                                args.threads, args.timeout, extra=extra)
        ev, bones, joints = {}, None, None
        if run.bundle:
            try:
                ev = evaluate(run.bundle, clip.data_dir)
            except InputError as e:
                run.status = f"bundle not evaluable: {e}"
            meta = json.load(open(os.path.join(run.bundle, "reconstruction.json")))
            bones = len(meta.get("bones", []))
            joints = len({tuple(round(x, 6) for x in b["head"]) for b in meta.get("bones", [])})
        rows.append([label, " ".join(extra), run.status, fmt(bones), fmt(joints), fmt(ev.get("PCK-T")),
                     fmt(ev.get("mIoU"), 3), fmt(run.wall_s)])
    table = markdown(["setting", "arguments", "status", "bones", "joints (distinct heads)", "PCK-T", "mIoU",
                      "total s"], rows)
    return (f"`s3o reconstruct --threads {args.threads}` on {CLIP} with a fresh cache per run, evaluated by "
            "`scripts/evaluate`. The bone count must fall as t_o falls; the learned skeleton must not make "
            "PCK-T and mIoU worse than no M-step.\n\n" + table + "\n")
