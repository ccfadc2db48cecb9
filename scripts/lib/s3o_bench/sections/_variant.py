"""A section that runs every clip with one setting changed from the default, with the same
measures as the reconstruction section (whose rows are the default), for the sections that show
what a setting trades."""
import os

from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown


def run_evaluated(args, clip, cli, workdir, extra):
    """`pipeline.run_clip` into workdir with `extra`, then `scripts/evaluate` on its bundle:
    (the run, the evaluation or {} when there is none, the status)."""
    run = pipeline.run_clip(clip, args.s3o, cli, workdir, args.threads, args.timeout, extra=extra)
    ev, status = {}, run.status
    if run.bundle:
        try:
            ev = evaluate(run.bundle, clip.data_dir)
        except InputError as e:
            status = f"bundle not evaluable: {e}"
    return run, ev, status


def run_variant(args, slug, extra, label):
    """Runs `s3o reconstruct ... EXTRA` on every clip (runs/<slug>-<clip>) and returns the
    markdown table; `label` names the run in the progress lines."""
    cli = pipeline.detect(args.s3o)
    rows = []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        if clip.problem:
            rows.append([clip.name, clip.problem] + ["—"] * 7)
            continue
        print(f"bench: {label}: {clip.name}", flush=True)
        run, ev, status = run_evaluated(args, clip, cli, os.path.join(args.cache, "runs", f"{slug}-{clip.slug}"),
                                        extra)
        rows.append([clip.name, status, fmt(ev.get("mIoU"), 3), fmt(ev.get("PCK-T")), fmt(ev.get("Chamfer"), 2),
                     fmt(ev.get("F@2%")), fmt(ev.get("CD-J2J"), 3), fmt(ev.get("folded_edges"), 1),
                     fmt(run.wall_s)])
    return markdown(["clip", "status", "mIoU", "PCK-T", "Chamfer %diag", "F@2%", "CD-J2J", "folded edges %",
                     "total s"], rows)
