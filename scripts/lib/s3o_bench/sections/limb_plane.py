"""Benchmark section: every clip without the limb-plane prior (`s3o reconstruct --limb-plane 0`),
with the same measures as the reconstruction section, whose rows are the same clips with the
prior at its default. It shows what holding the limbs to the body's plane of symmetry adds to the
joint solve, and what it costs on clips whose limbs do swing out of it."""
from ._variant import run_variant

NAME = "no-limb-plane"
TITLE = "Without the limb-plane prior: every clip with `--limb-plane 0` (issues 5 and 6)"
ORDER = 37


def run(args):
    table = run_variant(args, "no-limb-plane", ["--limb-plane", "0"], "no limb plane")
    return (f"`s3o reconstruct --threads {args.threads} --limb-plane 0` on every clip with a fresh cache per run, "
            "evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the same clips "
            "with the prior at its default (in the joint solve only). The prior holds each bone of a mirrored "
            "limb to bending in the body's plane of symmetry: its rotation out of that plane (abduction and "
            "twist, which a side view hardly sees) costs, its bending in it does not.\n\n" + table + "\n")
