"""Benchmark section: the rest prior (`s3o reconstruct --rest-prior 4`, off by default) on every
clip, with the same measures as the reconstruction section, whose rows are the same clips with
the prior off. It shows what the prior trades: steadier limbs (shape and joints on the rendered
clips) against the fit on clips whose poses stray far from the canonical one."""
import os

from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "rest-prior"
TITLE = "The rest prior: every clip with `--rest-prior 4` (off by default; issues 5 and 6)"
ORDER = 35

WEIGHT = "4"


def run(args):
    cli = pipeline.detect(args.s3o)
    rows = []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        if clip.problem:
            rows.append([clip.name, clip.problem] + ["—"] * 6)
            continue
        print(f"bench: rest prior: {clip.name}", flush=True)
        run = pipeline.run_clip(clip, args.s3o, cli, os.path.join(args.cache, "runs", f"rest-prior-{clip.slug}"),
                                args.threads, args.timeout, extra=["--rest-prior", WEIGHT])
        ev, status = {}, run.status
        if run.bundle:
            try:
                ev = evaluate(run.bundle, clip.data_dir)
            except InputError as e:
                status = f"bundle not evaluable: {e}"
        rows.append([clip.name, status, fmt(ev.get("mIoU"), 3), fmt(ev.get("PCK-T")), fmt(ev.get("Chamfer"), 2),
                     fmt(ev.get("F@2%")), fmt(ev.get("CD-J2J"), 3), fmt(run.wall_s)])
    table = markdown(["clip", "status", "mIoU", "PCK-T", "Chamfer %diag", "F@2%", "CD-J2J", "total s"], rows)
    return (f"`s3o reconstruct --threads {args.threads} --rest-prior {WEIGHT}` on every clip with a fresh cache "
            "per run, evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the "
            "same clips without the prior (the default). The prior holds each bone's rotation near the "
            "canonical pose in the joint solve, where the silhouette and the flow do not see it move (a leg "
            "turning towards the camera).\n\n" + table + "\n")
