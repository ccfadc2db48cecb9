"""Running the pipeline CLI (build/bin/s3o) on a clip: wall time and peak memory of every child
(os.wait4's rusage), the phases it reports in reconstruction.json."""
import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

PHASES = ("preprocess", "coarse", "fine")


@dataclass
class Measured:
    returncode: int
    wall_s: float
    peak_mb: float          # maximum resident set size of the child and its waited-for children
    last_line: str = ""
    timed_out: bool = False


def run_measured(cmd, log_path, timeout=None, env=None):
    """Runs cmd with output to log_path; returns its exit code, wall time and peak memory."""
    os.makedirs(os.path.dirname(os.path.abspath(log_path)), exist_ok=True)
    with open(log_path, "w") as log:
        t0 = time.monotonic()
        try:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
        except OSError as e:
            return Measured(127, 0.0, 0.0, f"cannot start {cmd[0]}: {e.strerror}")
        timed_out = []

        def kill():
            timed_out.append(True)
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

        timer = threading.Timer(timeout, kill) if timeout else None
        if timer:
            timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        if timer:
            timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)   # reaped here; Popen must not wait again
        wall = time.monotonic() - t0
    last = ""
    try:
        lines = [l.strip() for l in open(log_path, errors="replace") if l.strip()]
        last = lines[-1] if lines else ""
    except OSError:
        pass
    return Measured(proc.returncode, wall, usage.ru_maxrss / 1024.0, last[:300], bool(timed_out))


def detect(s3o):
    """What the CLI offers: {"available": bool, "reason": str, "subcommands": [...]}."""
    if not (os.path.isfile(s3o) and os.access(s3o, os.X_OK)):
        return {"available": False, "reason": f"{os.path.relpath(s3o)} is not built yet", "subcommands": []}
    try:
        r = subprocess.run([s3o, "--help"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        return {"available": False, "reason": f"{s3o} --help failed ({e})", "subcommands": []}
    text = r.stdout + r.stderr
    subs = [p for p in ("reconstruct",) + PHASES if re.search(rf"^\s*{p}\b", text, re.M)]
    if not subs:
        return {"available": False, "reason": "the s3o CLI has none of reconstruct, preprocess, coarse, fine yet",
                "subcommands": []}
    return {"available": True, "reason": "", "subcommands": subs}


@dataclass
class Run:
    status: str                           # "ok", or why there is no (full) result
    steps: list = field(default_factory=list)   # (subcommand, Measured)
    bundle: Optional[str] = None          # folder with a readable bundle, when one was written
    phases: dict = field(default_factory=dict)  # name -> seconds (reconstruction.json, else measured)
    peak_mb: Optional[float] = None
    wall_s: Optional[float] = None
    summary: dict = field(default_factory=dict)  # the last step's closing JSON summary, if it printed one


def closing_summary(log_path):
    """The JSON object a pipeline step prints last (the phase's summary: fine.json's keys for
    fine and reconstruct), from its log; {} when there is none."""
    try:
        lines = open(log_path, errors="replace").read().splitlines()
    except OSError:
        return {}
    for i in range(len(lines) - 1, -1, -1):
        if lines[i].startswith("{"):
            try:
                obj = json.loads("\n".join(lines[i:]))
            except ValueError:
                return {}
            return obj if isinstance(obj, dict) else {}
    return {}


def bundle_ready(path):
    return all(os.path.exists(os.path.join(path, n)) for n in ("reconstruction.json", "posed_vertices.npy",
                                                                 "faces.npy", "intrinsics.npy"))


def run_clip(clip, s3o, cli, workdir, threads=2, timeout=None, keep_cache=False, extra=()):
    """Runs `s3o reconstruct` (or the phases the CLI has, in order) on the clip into
    workdir/bundle with the cache workdir/cache (fresh unless keep_cache); `extra`: more
    arguments for every step."""
    if not cli["available"]:
        return Run(f"not yet available: {cli['reason']}")
    steps = ["reconstruct"] if "reconstruct" in cli["subcommands"] else [p for p in PHASES if p in cli["subcommands"]]
    bundle = os.path.join(workdir, "bundle")
    cache = os.path.join(workdir, "cache")
    shutil.rmtree(bundle, ignore_errors=True)
    if not keep_cache:
        shutil.rmtree(cache, ignore_errors=True)
    os.makedirs(workdir, exist_ok=True)
    run = Run("ok")
    for step in steps:
        cmd = [s3o, step, "--footage", clip.footage, "--masks", clip.masks, "--out", bundle, "--cache", cache,
               "--threads", str(threads)] + list(extra)
        m = run_measured(cmd, os.path.join(workdir, f"{step}.log"), timeout)
        run.steps.append((step, m))
        run.summary = closing_summary(os.path.join(workdir, f"{step}.log"))
        run.phases[f"{step}_s (measured)"] = round(m.wall_s, 2)
        if m.returncode != 0:
            why = "timed out" if m.timed_out else f"exit {m.returncode}"
            run.status = f"`s3o {step}` failed ({why}): {m.last_line}"
            break
    if not keep_cache:
        shutil.rmtree(cache, ignore_errors=True)    # flow caches are large; the bundle stays
    run.wall_s = sum(m.wall_s for _, m in run.steps)
    run.peak_mb = max((m.peak_mb for _, m in run.steps), default=None)
    if bundle_ready(bundle):
        run.bundle = bundle
        try:
            meta = json.load(open(os.path.join(bundle, "reconstruction.json")))
            phases = meta.get("phases") or {}
            if isinstance(phases, dict) and phases:
                run.phases = {k: v for k, v in phases.items() if isinstance(v, (int, float))}
        except (OSError, ValueError):
            pass
    elif run.status == "ok":
        run.status = f"no bundle yet (ran {', '.join(steps)})"
    return run
