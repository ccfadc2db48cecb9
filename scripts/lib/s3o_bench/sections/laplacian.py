"""Benchmark section: every clip with the Laplacian on the shape's displacement at its former
weight (`s3o reconstruct --laplacian 1`; 8 by default), with the same measures as the
reconstruction section, whose rows are the same clips at the default. It shows what the smooth
mesh of the default costs or gains the fit against the folded one of a weak Laplacian."""
from ._variant import run_variant

NAME = "laplacian"
TITLE = "A weak Laplacian: every clip with `--laplacian 1` (8 by default; issue 5)"
ORDER = 39
WEIGHT = "1"


def run(args):
    table = run_variant(args, "laplacian", ["--laplacian", WEIGHT], f"Laplacian {WEIGHT}")
    return (f"`s3o reconstruct --threads {args.threads} --laplacian {WEIGHT}` on every clip with a fresh cache "
            "per run, evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the "
            "same clips at the default weight 8. The Laplacian of the canonical shape's displacement from its "
            "last even resampling (pixels per canonical unit, the joint solve only) holds neighbouring vertices "
            "to moving together; the silhouette and flow terms each pull their own vertex, and at weight 1 "
            "they fold the surface (the folded edges column of both tables).\n\n" + table + "\n")
