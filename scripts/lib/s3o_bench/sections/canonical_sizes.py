"""Benchmark section: the canonical frame at five working sizes (issues 4 and 5). The coarse
phase's choice of frame is discrete, and everything after starts from it, so a user who sets
`--working-size` should get the same frame as the default does. `s3o coarse --working-size W`
on every clip at each size, with a fresh cache: the frame chosen and the reason the summary
gives, and per clip how many frames apart the choices lie."""
import os
import shutil

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "canonical-sizes"
TITLE = "The canonical frame at five working sizes (issues 4 and 5)"
ORDER = 21

SIZES = [400, 480, 560, 640, 720]
DEFAULT_SIZE = 480  # the library's working size
NEAR = 2  # frames: neighbours this close show the same view


def spread(frames):
    """How many frames apart the choices lie (0: the same frame at every size), '—' when a run
    is missing."""
    if not frames or any(f is None for f in frames):
        return "—"
    return str(max(frames) - min(frames))


def run(args):
    rows, reasons = [], []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        if clip.problem:
            rows.append([clip.name] + ["—"] * len(SIZES) + ["—", clip.problem])
            continue
        frames, said, status = [], {}, "ok"
        for size in SIZES:
            work = os.path.join(args.cache, "runs", f"{clip.slug}-canonical-{size}")
            shutil.rmtree(work, ignore_errors=True)
            cmd = [args.s3o, "coarse", "--footage", clip.footage, "--masks", clip.masks, "--out",
                   os.path.join(work, "bundle"), "--cache", os.path.join(work, "cache"), "--threads",
                   str(args.threads), "--working-size", str(size), "--json", "--quiet"]
            print(f"bench: canonical-sizes: {clip.name} at {size}", flush=True)
            m = pipeline.run_measured(cmd, os.path.join(work, "coarse.log"), args.timeout)
            shutil.rmtree(os.path.join(work, "cache"), ignore_errors=True)
            if m.returncode != 0:
                frames.append(None)
                status = f"failed at {size}: {m.last_line}"
                continue
            s = pipeline.closing_summary(os.path.join(work, "coarse.log"))
            frames.append(s.get("canonical_frame"))
            said[size] = s.get("canonical_reason", "—")
        rows.append([clip.name] + [fmt(f) for f in frames] + [spread(frames), status])
        # The default size's reason, and that of every size whose choice lies farther from it.
        default = frames[SIZES.index(DEFAULT_SIZE)]
        for size, f in zip(SIZES, frames):
            if size in said and (size == DEFAULT_SIZE or default is None or abs(f - default) > NEAR):
                reasons.append(f"- {clip.name} at {size}: {said[size]}")
    table = markdown(["clip"] + [f"frame at {s}" for s in SIZES] + ["frames apart", "status"], rows)
    return (f"`s3o coarse --threads {args.threads} --working-size W` for W in {', '.join(map(str, SIZES))}, with "
            "a fresh cache per run. A size above the footage's own long side keeps the footage's own, and a "
            "small subject raises it (`--subject-size`). Goal: the same side view at every size, since the "
            f"whole reconstruction starts from it; \"frames apart\" is how far the choices lie from each other, "
            f"and frames {NEAR} or fewer apart show the same view.\n\n" + table +
            f"\n\nThe reasons the coarse phase gave (`canonical_reason` of its summary) at {DEFAULT_SIZE}, and at "
            f"any size whose frame lies more than {NEAR} from that one:\n\n" + "\n".join(reasons) + "\n")
