"""Benchmark section: how far the figures move under a setting that should not matter. Our runs
are deterministic (same input, settings and thread count, same result), so a spread over runs
must come from a nuisance setting: the canonical mesh's size (`--mesh-vertices` 1800, 2000 = the
default, 2200). Per clip, each run's PCK-T, mIoU, F@2% and CD-J2J, then their mean and sample
standard deviation (the paper reports standard deviations over runs). The clips of the
segmentation section's end-to-end table also run from our masks (`--box`), so that the gap of
issue 8 has a spread beside it."""
import os
import statistics

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown
from . import segmentation
from ._variant import run_evaluated

NAME = "stability"
TITLE = "Stability: every clip at three mesh sizes, mean and standard deviation (issues 5, 6 and 8)"
ORDER = 40

SIZES = ("1800", "2000", "2200")
MEASURES = (("PCK-T", 1), ("mIoU", 3), ("F@2%", 1), ("CD-J2J", 3))


def spread(values, digits):
    """'mean ± sd' of the values that are there (sd over at least two), '—' when none are."""
    xs = [v for v in values if v is not None]
    if not xs:
        return "—"
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return f"{statistics.fmean(xs):.{digits}f} ± {sd:.{digits}f}"


def given_runs(args, clip, cli):
    """(evaluation, {} when there is none, and status) per mesh size, from the clip's own masks."""
    out = []
    for size in SIZES:
        print(f"bench: stability: {clip.name}, --mesh-vertices {size}", flush=True)
        work = os.path.join(args.cache, "runs", f"stability-{clip.slug}-{size}")
        _, ev, status = run_evaluated(args, clip, cli, work, ["--mesh-vertices", size])
        out.append((ev, status))
    return out


def box_runs(args, clip):
    """As given_runs, from our masks (the box of the first frame's mask, as the segmentation
    section)."""
    out = []
    for size in SIZES:
        print(f"bench: stability: {clip.name} from the box, --mesh-vertices {size}", flush=True)
        work = os.path.join(args.cache, "runs", f"stability-{clip.slug}-box-{size}")
        ev, _, status = segmentation.reconstruct(args, clip, work, "box", extra=["--mesh-vertices", size])
        out.append((ev, status))
    return out


def row(name, source, runs):
    evs = [ev or {} for ev, _ in runs]
    bad = sorted({s for _, s in runs if s != "ok"})
    cells = [name, source, "ok" if not bad else "; ".join(bad),
             " / ".join(fmt(e.get("PCK-T")) for e in evs)]
    cells += [spread([e.get(m) for e in evs], d) for m, d in MEASURES]
    return cells, [e.get("PCK-T") for e in evs]


def run(args):
    cli = pipeline.detect(args.s3o)
    rows, gaps = [], []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        if clip.problem:
            rows.append([clip.name, "given masks", clip.problem] + ["—"] * (1 + len(MEASURES)))
            continue
        cells, given = row(clip.name, "given masks", given_runs(args, clip, cli))
        rows.append(cells)
        if clip.name in segmentation.END_TO_END:
            cells, ours = row(clip.name, "our masks (box)", box_runs(args, clip))
            rows.append(cells)
            pairs = [g - o for g, o in zip(given, ours) if g is not None and o is not None]
            gaps.append([clip.name, " / ".join(fmt(x) for x in pairs), spread(pairs, 1)])
    table = markdown(["clip", "masks", "status", f"PCK-T at {' / '.join(SIZES)} vertices"]
                     + [f"{m} mean ± sd" for m, _ in MEASURES], rows)
    text = (f"`s3o reconstruct --threads {args.threads} --mesh-vertices V` for V = {', '.join(SIZES)} (2000 is "
            "the default) with a fresh cache per run, evaluated by `scripts/evaluate`; sd is the sample "
            "standard deviation of the three. Each run is deterministic, so the spread is what a small "
            "change of the mesh does: a change of a setting that moves a figure by less than its sd here "
            "is not shown to matter by one run.\n\n" + table + "\n")
    if gaps:
        text += ("\nThe gap of issue 8 (PCK-T from the given masks less PCK-T from ours) at each mesh size:\n\n"
                 + markdown(["clip", f"gap at {' / '.join(SIZES)} vertices", "mean ± sd"], gaps) + "\n")
    return text
