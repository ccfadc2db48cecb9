"""scripts/bench [--only NAME ...] [--clips CLIP ...] [--out docs/BENCHMARKS.md] ..."""
import argparse
import datetime
import importlib
import os
import pkgutil
import platform
import shlex
import sys
import time

from . import document
from .clips import REPO, default_names


def discover():
    """Section modules of s3o_bench/sections, in ORDER then name. Each must have NAME, TITLE
    (one line) and run(args) -> str."""
    from . import sections
    mods = []
    for info in pkgutil.iter_modules(sections.__path__):
        if info.name.startswith("_"):
            continue
        m = importlib.import_module(f"{sections.__name__}.{info.name}")
        if not all(hasattr(m, a) for a in ("NAME", "TITLE", "run")):
            raise SystemExit(f"bench: section module {info.name} needs NAME, TITLE and run(args)")
        mods.append(m)
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 50), m.NAME))


def parser():
    p = argparse.ArgumentParser(prog="scripts/bench", description=(
        "Run the pipeline on clips, measure wall time per phase and peak memory, evaluate, and "
        "rewrite the chosen sections of docs/BENCHMARKS.md (between <!-- bench:NAME --> markers)."))
    p.add_argument("--only", nargs="+", metavar="NAME", help="sections to run (default: all; --list shows them)")
    p.add_argument("--clips", nargs="+", metavar="CLIP",
                   help="clip names or data folders (default: every ../shared/data/davis sequence, "
                        "horse-gallop, creature-s1, creature-s2)")
    p.add_argument("--out", default=os.path.join(REPO, "docs", "BENCHMARKS.md"), help="the document to update")
    p.add_argument("--cache", default=os.environ.get("S3O_BENCH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "s3o", "bench"),
        help="where rendered clips and runs go (default ~/.cache/s3o/bench)")
    p.add_argument("--s3o", default=os.path.join(REPO, "build", "bin", "s3o"), help="the pipeline CLI")
    p.add_argument("--threads", type=int, default=2, help="--threads given to the pipeline (default 2)")
    p.add_argument("--timeout", type=float, default=4 * 3600, help="seconds allowed per pipeline child")
    p.add_argument("--rerender", action="store_true", help="render the rendered clips again")
    p.add_argument("--keep-cache", action="store_true", help="let the pipeline reuse its cache between runs")
    p.add_argument("--list", action="store_true", help="list the sections and exit")
    return p


def machine_line():
    try:
        load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    return f"{os.cpu_count()} cores, {platform.system()} {platform.release()}, load average {load} at start"


def main(argv):
    args = parser().parse_args(argv)
    mods = discover()
    if args.list:
        for m in mods:
            print(f"{m.NAME:16s} {m.TITLE}")
        return 0
    names = {m.NAME for m in mods}
    unknown = [n for n in (args.only or []) if n not in names]
    if unknown:
        print(f"bench: no section named {', '.join(unknown)} (there are {', '.join(sorted(names))}).", file=sys.stderr)
        return 2
    chosen = [m for m in mods if not args.only or m.NAME in args.only]
    args.clip_names = args.clips or default_names()
    args.repo = REPO
    os.makedirs(args.cache, exist_ok=True)
    command = "scripts/bench" + ("" if not argv else " " + shlex.join(argv))
    blocks = {}
    for m in chosen:
        t0 = time.monotonic()
        print(f"bench: section {m.NAME}: {m.TITLE}", flush=True)
        stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
        body = m.run(args)
        took = time.monotonic() - t0
        blocks[m.NAME] = (f"## {m.TITLE}\n\n_Made by `{command}` on {stamp} ({machine_line()}); "
                          f"the section took {took:.0f} s._\n\n{body.strip()}\n")
        # write after each section, so a long run keeps what it has measured
        document.update(args.out, {m.NAME: blocks[m.NAME]}, [x.NAME for x in mods])
        print(f"bench: wrote section {m.NAME} to {args.out} ({took:.0f} s)", flush=True)
    return 0
