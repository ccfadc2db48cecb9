"""Benchmark section: how much the canonical frame decides (issues 5 and 8). The coarse phase
lifts one frame's 2D skeleton, chosen among the side views (`canonical_candidates` of its
summary); everything after starts from that lift. Here `s3o reconstruct` runs with the automatic
choice, then with `--canonical-frame F` for every other candidate, from the given masks and, on
the segmentation section's end-to-end clips, from our masks (`--box`): per run the frame's 2D
endpoints, mirrored pairs, bones, PCK-T and mIoU, and per clip and masks the range of PCK-T over
the candidates."""
import os

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown
from . import segmentation
from ._variant import run_evaluated

NAME = "canonical"
TITLE = "The canonical frame: every side-view candidate lifted in turn (issues 5 and 8)"
ORDER = 32

CLIPS = ["dog"]


def given_run(args, clip, cli, slug, extra):
    """(evaluation or {}, closing summary, status) of one run from the clip's own masks."""
    run, ev, status = run_evaluated(args, clip, cli, os.path.join(args.cache, "runs", slug), extra)
    return ev, run.summary, status


def box_run(args, clip, cli, slug, extra):
    """As given_run, from our masks (the box of the first frame's mask, as the segmentation
    section)."""
    work = os.path.join(args.cache, "runs", slug)
    ev, _, status = segmentation.reconstruct(args, clip, work, "box", extra=extra)
    return ev or {}, pipeline.closing_summary(os.path.join(work, "reconstruct.log")), status


def pckt_range(values):
    """'lowest – highest' of the PCK-T figures that are there, '—' when none are."""
    xs = [v for v in values if v is not None]
    return f"{fmt(min(xs))} – {fmt(max(xs))}" if xs else "—"


def source_rows(args, clip, cli, source, runner):
    """The rows of one clip from one source of masks (the automatic choice first, then each
    other candidate) and its summary row."""
    tag = "box-" if runner is box_run else ""
    print(f"bench: canonical: {clip.name}, {source}, automatic", flush=True)
    ev, summary, status = runner(args, clip, cli, f"canonical-{clip.slug}-{tag}auto", [])
    coarse = summary.get("coarse") or {}
    chosen = coarse.get("canonical_frame")
    candidates = coarse.get("canonical_candidates") or []
    runs = [(chosen, "automatic", ev, summary, status)]
    for f in candidates:
        if f == chosen:
            continue
        print(f"bench: canonical: {clip.name}, {source}, frame {f}", flush=True)
        e, s, st = runner(args, clip, cli, f"canonical-{clip.slug}-{tag}{f}", ["--canonical-frame", str(f)])
        runs.append((f, f"--canonical-frame {f}", e, s, st))
    rows = []
    for f, how, e, s, st in runs:
        c = s.get("coarse") or {}
        rows.append([clip.name, source, fmt(f), how, st, fmt(c.get("endpoints")), fmt(c.get("symmetric_pairs")),
                     fmt(s.get("bones")), fmt(e.get("PCK-T")), fmt(e.get("mIoU"), 3)])
    verdict = [clip.name, source, ", ".join(str(f) for f in candidates) or "—", fmt(ev.get("PCK-T")),
               pckt_range([e.get("PCK-T") for _, _, e, _, _ in runs])]
    return rows, verdict


def run(args):
    cli = pipeline.detect(args.s3o)
    rows, verdicts = [], []
    for clip in clipmod.resolve(args.clips or CLIPS, args.cache, args.rerender):
        if clip.problem:
            verdicts.append([clip.name, "—", "—", "—", clip.problem])
            continue
        sources = [("given masks", given_run)]
        if clip.name in segmentation.END_TO_END:
            sources.append(("our masks (box)", box_run))
        for source, runner in sources:
            r, v = source_rows(args, clip, cli, source, runner)
            rows += r
            verdicts.append(v)
    table = markdown(["clip", "masks", "canonical frame", "chosen by", "status", "endpoints", "mirrored pairs",
                      "bones", "PCK-T", "mIoU"], rows)
    summary = markdown(["clip", "masks", "side-view candidates", "PCK-T, automatic choice",
                        "PCK-T over the candidates"], verdicts)
    return (f"`s3o reconstruct --threads {args.threads}` with a fresh cache per run, then the same with "
            "`--canonical-frame F` for every other side view the coarse phase chose among "
            "(`canonical_candidates` of its summary), evaluated by `scripts/evaluate`; from the given masks, "
            "and on the segmentation section's end-to-end clips also from our masks (`--box`, the box of the "
            "first frame's mask). Endpoints and mirrored pairs are the lifted frame's (the coarse summary's "
            "`endpoints` and `symmetric_pairs`).\n\n" + table + "\n\n" + summary + "\n")
