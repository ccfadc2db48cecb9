"""The main table: the pipeline on every clip, timed and evaluated, beside the paper."""
import os

from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate

from .. import clips as clipmod
from .. import paper, pipeline
from ..table import fmt, markdown

NAME = "reconstruction"
TITLE = "Reconstruction: the pipeline on every clip, timed and evaluated, beside the paper"
ORDER = 10

KNOWN_PHASES = ["preprocess_s", "coarse_s", "fine_s"]


def _evaluate(bundle, data, zero=False):
    try:
        return evaluate(bundle, data, zero=zero, frame_aligned=not zero), None
    except InputError as e:
        return None, str(e)


def run(args):
    cli = pipeline.detect(args.s3o)
    rows, phase_keys = [], []
    results = []
    for clip in clipmod.resolve(args.clip_names, args.cache, args.rerender):
        if clip.problem:
            results.append((clip, None, None, None, clip.problem))
            continue
        print(f"bench: {clip.name}: running the pipeline", flush=True)
        base, _ = _evaluate(None, clip.data_dir, zero=True)
        run = pipeline.run_clip(clip, args.s3o, cli, os.path.join(args.cache, "runs", clip.slug), args.threads,
                                args.timeout, args.keep_cache)
        ev, err = (None, None)
        status = run.status
        if run.bundle:
            ev, err = _evaluate(run.bundle, clip.data_dir)
            if err:
                status = f"bundle not evaluable: {err}"
        for k in run.phases:
            if k not in phase_keys:
                phase_keys.append(k)
        results.append((clip, run, base, ev, status))
    phase_keys.sort(key=lambda k: (KNOWN_PHASES.index(k) if k in KNOWN_PHASES else len(KNOWN_PHASES), k))
    header = (["clip", "frames", "status"] + [k.replace("_s", " s") for k in phase_keys] +
              ["total s", "peak MB", "mIoU", "PCK-T", "no motion", "paper S3O PCK-T", "Chamfer %diag", "F@2%",
               "F@2% each frame", "bones (true)", "CD-J2J", "CD-J2J each frame", "legs ≥2 bones",
               "epochs (settled)", "off the flow px", "bone jumps", "folded edges %"])
    for clip, run, base, ev, status in results:
        ev = ev or {}
        base = base or {}
        bones = "—"
        if ev.get("bones") is not None or ev.get("bones_true") is not None:
            bones = f"{fmt(ev.get('bones'))} ({fmt(ev.get('bones_true'))})"
        legs = ev.get("leg_bones") or {}
        legs = (f"{sum(c >= 2 for c in legs.values())}/{len(legs)} ({', '.join(str(c) for c in legs.values())})"
                if legs else "—")
        jumps = f"{ev['bone_jumps']} of {ev['bone_steps']}" if "bone_jumps" in ev else "—"
        summary = run.summary if run else {}
        epochs = "—"
        if isinstance(summary.get("epochs_run"), int):
            settled = summary.get("skeleton_settled_after") or 0
            epochs = f"{summary['epochs_run']} ({f'M-step {settled}' if settled else 'no'})"
        rows.append([clip.name, fmt(clip.frames if clip.data_dir else None), status]
                    + [fmt(run.phases.get(k) if run else None) for k in phase_keys]
                    + [fmt(run.wall_s if run and run.steps else None), fmt(run.peak_mb if run and run.steps else None, 0),
                       fmt(ev.get("mIoU"), 3), fmt(ev.get("PCK-T")), fmt(base.get("PCK-T")),
                       fmt(paper.PCKT_S3O.get(clip.name)), fmt(ev.get("Chamfer"), 2), fmt(ev.get("F@2%")),
                       fmt(ev.get("F@2%_frame_aligned")), bones, fmt(ev.get("CD-J2J"), 3),
                       fmt(ev.get("CD-J2J_frame_aligned"), 3), legs, epochs, fmt(ev.get("flow_error"), 2),
                       jumps, fmt(ev.get("folded_edges"), 1)])
    where = os.path.relpath(args.s3o, args.repo) if os.path.abspath(args.s3o).startswith(args.repo + os.sep) else args.s3o
    cli_line = (f"Pipeline: `{where}` with subcommands "
                f"{', '.join(cli['subcommands'])}; each clip ran with `--threads {args.threads}` and a fresh cache."
                if cli["available"] else f"Pipeline: not yet available ({cli['reason']}); the rows give what exists.")
    notes = f"""{cli_line}

- Phase columns are the `phases` of the bundle's `reconstruction.json` (seconds), or, without a
  bundle, the wall time of each `s3o` child as measured here. total s: wall time of all
  children; peak MB: the largest resident set of any child (`os.wait4`).
- mIoU, PCK-T: `scripts/evaluate` (agrees with `../shared/tools/pckt.py`, see the evaluator
  section). "no motion": PCK-T of keypoints that stay where they were (`--zero`), the floor.
- Chamfer and F@2%: against the true meshes of rendered clips after the one similarity
  transform that best aligns the whole sequence, relative to the true bounding-box diagonal
  (percent). The paper's AMA figures are in centimetres on humans, so they are not comparable
  number for number. F@2% each frame: the same with each frame aligned on its own
  (`scripts/evaluate --frame-aligned`), the posed shape apart from where the model stands and
  how large it is. CD-J2J: mean true-joint to nearest predicted joint and back, halved, over
  the body length; CD-J2J each frame: the same under each frame's own alignment, the
  skeleton's articulation apart from where the model stands; bones: predicted (true).
  legs ≥2 bones: of the true legs, how many the learned skeleton gives at least two bones
  (in brackets, each leg's count: the predicted leaf nearest its foot tip and its ancestors up
  to the first branch; `metrics.leg_bones`).
- epochs (settled): the E-steps the fine phase ran, and the M-step after which the skeleton
  stopped changing (no bone added, removed or re-parented, no joint moved by more than 1% of
  its extent), which ends the alternation after one more E-step; "no": it still changed at
  the last M-step, and the `--epochs` ceiling ended it. From the summary `s3o reconstruct` prints
  (`epochs_run`, `skeleton_settled_after`).
- off the flow px: how far the posed surface lands from where the footage's own optical flow
  (OpenCV's DIS, computed by the evaluator) carries it between consecutive frames, the median
  over the frame pairs in original pixels (`s3o_eval.motion.flow_agreement`): a model that
  follows the subject stays near the flow, one that slides over it or jumps does not. It needs
  no truth, so it judges goat and libby too. bone jumps: the steps in which a bone turns by
  more than 60° between consecutive frames, of all bones' steps (`s3o_eval.motion.bone_jumps`).
- folded edges %: of the rest shape's edges, those whose two faces turn more than 90° apart
  (`s3o_eval.surface.folded_fraction`): creases a body's skin does not have, which an animator
  sees as a crumpled mesh.
- Rendered clips (`scripts/render_groundtruth`, cached in `{args.cache}`): horse-gallop is
  `../shared/data/meshseq/horse-gallop.npz` seen through a 90° camera sweep; creature-s1 and
  creature-s2 are the built-in creature, seeds 1 and 2, with 90° and 180° sweeps (PlanetZoo-like).
"""
    return "\n".join([markdown(header, rows), "", notes, "The paper's figures for the same measures:", "",
                      paper.paper_table()])
