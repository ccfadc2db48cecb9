"""Benchmark section: preprocessing of DAVIS dog, optical-flow methods compared (issue 2).

Each method runs `s3o preprocess` in a fresh cache (wall time and peak memory of that
process, from os.wait4), then is scored from the cache entry it wrote:
- warped-mask IoU: the next frame's mask warped back through the forward flow against this
  frame's mask (a flow that follows the subject scores high; the identity scores the
  masks' own overlap, the row "no flow"),
- photometric error on the subject: mean |I_t - I_{t+1}(p + f(p))| over mask pixels (0-255),
- reliable share: foreground pixels passing the forward-backward check.
"""
import json
import os
import pathlib
import subprocess
import tempfile
import time

import cv2
import numpy as np

NAME = "preprocess"
TITLE = "Preprocessing: footage and optical flow, methods compared (issue 2)"

ROOT = pathlib.Path(__file__).resolve().parents[4]
METHODS = [("dis", "ultrafast"), ("dis", "fast"), ("dis", "medium"), ("farneback", None),
           ("pcaflow", None), ("rlof", None), ("deepflow", None), ("tvl1", None)]


def _run_measured(cmd):
    """Runs cmd; returns (returncode, stdout, wall seconds, peak resident MB)."""
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        return proc.returncode, out.read().decode(), wall, usage.ru_maxrss / 1024.0


def _warp(image, flow):
    h, w = flow.shape[:2]
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    return cv2.remap(image, gx + flow[..., 0], gy + flow[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def score(entry):
    """Quality figures of a cache entry (a folder holding masks.npy, frames.npy, flow)."""
    entry = pathlib.Path(entry)
    masks = np.load(entry / "masks.npy") > 0
    frames = np.load(entry / "frames.npy")
    fwd = np.load(entry / "flow_forward.npy")
    valid = np.load(entry / "valid_forward.npy") > 0
    ious, identity, photo, reliable = [], [], [], []
    for t in range(len(fwd)):
        warped = _warp(masks[t + 1].astype(np.float32), fwd[t]) >= 0.5
        ious.append((warped & masks[t]).sum() / max(1, (warped | masks[t]).sum()))
        identity.append((masks[t + 1] & masks[t]).sum() / max(1, (masks[t + 1] | masks[t]).sum()))
        g0 = cv2.cvtColor(frames[t], cv2.COLOR_BGR2GRAY).astype(np.float32)
        g1 = cv2.cvtColor(frames[t + 1], cv2.COLOR_BGR2GRAY).astype(np.float32)
        photo.append(np.abs(g0 - _warp(g1, fwd[t]))[masks[t]].mean())
        reliable.append(valid[t][masks[t]].mean())
    return {"warped_iou": float(np.mean(ious)), "identity_iou": float(np.mean(identity)),
            "photometric": float(np.mean(photo)), "reliable": float(np.mean(reliable))}


def run(args=None):
    cli = pathlib.Path(getattr(args, "build", None) or ROOT / "build") / "bin" / "s3o"
    dog = ROOT.parent / "shared" / "data" / "davis" / "dog"
    if not dog.exists():
        return f"Skipped: {dog} is absent on this machine.\n"
    if not cli.exists():
        return f"Skipped: {cli} is not built (run scripts/setup).\n"
    threads = int(getattr(args, "threads", 2) or 2)
    rows = []
    identity = None
    for method, preset in METHODS:
        with tempfile.TemporaryDirectory() as cache:
            cmd = [str(cli), "preprocess", "--footage", str(dog / "frames"), "--masks",
                   str(dog / "masks"), "--cache", cache, "--threads", str(threads), "--quiet",
                   "--json", "--flow", method]
            if preset:
                cmd += ["--dis-preset", preset]
            rc, out, wall, mem = _run_measured(cmd)
            if rc != 0:
                rows.append((method, preset, None, None, None, None))
                continue
            summary = json.loads(out)
            s = score(summary["cache_entry"])
            identity = s["identity_iou"]
            rows.append((method, preset, summary, wall, mem, s))
    frames = 60
    lines = [
        f"DAVIS `dog`, {frames} frames 854x480, working size 480x270, {threads} threads, "
        "forward and backward flow with the forward-backward check, cache written. "
        "Goal: at least 30 frames per second, flow included.",
        "",
        "| flow | wall s | frames/s | flow s | read s | write s | peak MB | warped-mask IoU | "
        "photometric err | reliable on subject |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for method, preset, summary, wall, mem, s in rows:
        label = f"{method} ({preset})" if preset else method
        if summary is None:
            lines.append(f"| {label} | failed | | | | | | | | |")
            continue
        t = summary.get("timings", {})
        lines.append(
            f"| {label} | {wall:.2f} | {frames / wall:.0f} | {t.get('flow_s', float('nan')):.2f} | "
            f"{t.get('read_s', float('nan')):.2f} | {t.get('write_s', float('nan')):.2f} | "
            f"{mem:.0f} | {s['warped_iou']:.3f} | {s['photometric']:.1f} | {s['reliable']:.3f} |")
    if identity is not None:
        lines.append(f"| no flow (identity) | | | | | | | {identity:.3f} | | |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run())
