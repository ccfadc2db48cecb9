"""Benchmark section: every clip without the texture term (`s3o reconstruct --texture 0`), with
the same measures as the reconstruction section, whose rows are the same clips with the term at
its default. It shows what the vertex colours add to the joint solve."""
from ._variant import run_variant

NAME = "no-texture"
TITLE = "Without the texture term: every clip with `--texture 0` (issue 5)"
ORDER = 36


def run(args):
    table = run_variant(args, "no-texture", ["--texture", "0"], "no texture")
    return (f"`s3o reconstruct --threads {args.threads} --texture 0` on every clip with a fresh cache per run, "
            "evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the same clips "
            "with the texture term at its default (10, in the joint solve only). The term holds each visible "
            "vertex to the colour it showed in the canonical frame.\n\n" + table + "\n")
