"""Benchmark section: masks from the footage itself (issue 8). Per DAVIS clip, `s3o masks`
from a box taken from the ground-truth mask of the first frame, scored against the DAVIS
masks by the mean IoU over the frames (DAVIS J); then, end to end on dog, the reconstruction
from our masks (`s3o reconstruct --box`) beside the one from the given masks."""
import json
import os
import shutil

import cv2
import numpy as np

from s3o_eval.errors import InputError
from s3o_eval.evaluation import evaluate

from .. import clips as clipmod
from .. import pipeline
from ..table import fmt, markdown

NAME = "segmentation"
TITLE = "Segmentation: masks from a box on the first frame (issue 8)"
ORDER = 25

DAVIS = ("dog", "goat", "libby", "breakdance", "horsejump-high")
END_TO_END = ("dog",)
MUST, AIM = 0.75, 0.85


def read_masks(folder):
    names = sorted(n for n in os.listdir(folder) if n.lower().endswith(".png"))
    return [cv2.imread(os.path.join(folder, n), cv2.IMREAD_GRAYSCALE) > 0 for n in names]


def box_of(mask):
    """The box X0,Y0,X1,Y1 (continuous pixels) just holding the mask's pixels."""
    ys, xs = np.nonzero(mask)
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def iou(a, b):
    u = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / u) if u else 1.0


def score(ours, truth):
    """Per-frame IoU of two mask lists (resized to the truth's size when they differ)."""
    if len(ours) != len(truth):
        raise ValueError(f"{len(ours)} masks against {len(truth)} true ones")
    out = []
    for o, t in zip(ours, truth):
        if o.shape != t.shape:
            o = cv2.resize(o.astype(np.uint8), (t.shape[1], t.shape[0]), interpolation=cv2.INTER_NEAREST) > 0
        out.append(iou(o, t))
    return out


def masks_row(args, clip):
    truth = read_masks(clip.masks)
    box = box_of(truth[0])
    work = os.path.join(args.cache, "runs", clip.slug + "-masks")
    shutil.rmtree(work, ignore_errors=True)
    out = os.path.join(work, "masks")
    cmd = [args.s3o, "masks", "--footage", clip.footage, "--box", ",".join(map(str, box)), "--box-frame", "0",
           "--out", out, "--threads", str(args.threads), "--json", "--quiet"]
    print(f"bench: {clip.name}: masks from the box {box}", flush=True)
    m = pipeline.run_measured(cmd, os.path.join(work, "masks.log"), args.timeout)
    if m.returncode != 0:
        return [clip.name, fmt(len(truth)), ",".join(map(str, box)), "—", "—", "—", fmt(m.wall_s),
                f"failed: {m.last_line}"], None
    j = score(read_masks(out), truth)
    mean = float(np.mean(j))
    shutil.rmtree(work, ignore_errors=True)
    status = "aim met" if mean >= AIM else ("met" if mean >= MUST else "below the must")
    return [clip.name, fmt(len(truth)), ",".join(map(str, box)), fmt(mean, 3), fmt(float(np.min(j)), 3),
            fmt(float(np.mean(j[-10:])), 3), fmt(m.wall_s), status], mean


def reconstruct(args, clip, work, source, extra=()):
    """`s3o reconstruct ... EXTRA` from the given masks or from the box; (evaluation, wall s,
    status)."""
    shutil.rmtree(work, ignore_errors=True)
    bundle, cache = os.path.join(work, "bundle"), os.path.join(work, "cache")
    cmd = [args.s3o, "reconstruct", "--footage", clip.footage, "--out", bundle, "--cache", cache,
           "--threads", str(args.threads), "--quiet"]
    if source == "given":
        cmd += ["--masks", clip.masks]
    else:
        cmd += ["--box", ",".join(map(str, box_of(read_masks(clip.masks)[0]))), "--box-frame", "0"]
    cmd += list(extra)
    m = pipeline.run_measured(cmd, os.path.join(work, "reconstruct.log"), args.timeout)
    shutil.rmtree(cache, ignore_errors=True)
    if m.returncode != 0:
        return None, m.wall_s, f"failed: {m.last_line}"
    try:
        return evaluate(bundle, clip.data_dir), m.wall_s, "ok"
    except InputError as e:
        return None, m.wall_s, f"bundle not evaluable: {e}"


def run(args):
    names = [n for n in args.clip_names if n in DAVIS] or list(DAVIS)
    rows, means = [], []
    for clip in clipmod.resolve(names, args.cache):
        if clip.problem:
            rows.append([clip.name, "—", "—", "—", "—", "—", "—", clip.problem])
            continue
        row, mean = masks_row(args, clip)
        rows.append(row)
        if mean is not None:
            means.append(mean)
    table = markdown(["clip", "frames", "box (frame 0)", "mean IoU (J)", "worst frame", "last 10 frames",
                      "wall s", f"status (must {MUST}, aim {AIM})"], rows)
    e2e = []
    for clip in clipmod.resolve([n for n in END_TO_END if n in names], args.cache):
        if clip.problem:
            continue
        print(f"bench: {clip.name}: reconstruct from the given masks and from the box", flush=True)
        base = os.path.join(args.cache, "runs", clip.slug + "-segmentation")
        given, t_given, s_given = reconstruct(args, clip, os.path.join(base, "given"), "given")
        ours, t_ours, s_ours = reconstruct(args, clip, os.path.join(base, "box"), "box")
        g, o = given or {}, ours or {}
        gap = (g["PCK-T"] - o["PCK-T"]) if given and ours else None
        e2e.append([clip.name, fmt(g.get("PCK-T")), fmt(o.get("PCK-T")), fmt(gap), fmt(g.get("mIoU"), 3),
                    fmt(o.get("mIoU"), 3), fmt(t_given), fmt(t_ours), f"{s_given} / {s_ours}"])
    e2e_table = markdown(["clip", "PCK-T given masks", "PCK-T our masks", "gap (must <= 8, aim <= 3)",
                          "mIoU given", "mIoU ours", "wall s given", "wall s ours (masks included)", "status"], e2e)
    return (f"`s3o masks --box X0,Y0,X1,Y1 --box-frame 0 --threads {args.threads}`, the box the bounding box "
            "of the first frame's DAVIS mask; mean IoU over every frame against the DAVIS masks (the DAVIS "
            "J measure; SAM-based video segmentation scores about 0.9). \"last 10 frames\": the mean over "
            "the last ten, where drift shows.\n\n" + table + "\n\n"
            f"End to end: `s3o reconstruct --threads {args.threads}` with `--masks` (the DAVIS masks) and with "
            "`--box` (our masks, made and cached by the run), each with a fresh cache, evaluated by "
            "`scripts/evaluate` (PCK-T, and mIoU against the DAVIS masks).\n\n" + e2e_table + "\n")
