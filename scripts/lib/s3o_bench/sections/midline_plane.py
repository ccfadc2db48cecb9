"""Benchmark section: every clip with the midline-plane prior on (`s3o reconstruct --midline-plane
15`; off by default), with the same measures as the reconstruction section, whose rows are the same
clips without it. It shows what holding the bones without a mirror (spine, neck, head, tail) to
bending in the body's plane of symmetry does to the shape and to the fit."""
from ._variant import run_variant

NAME = "midline-plane"
TITLE = "The midline-plane prior: every clip with `--midline-plane 15` (off by default; issues 5 and 6)"
ORDER = 38


def run(args):
    table = run_variant(args, "midline-plane", ["--midline-plane", "15"], "midline plane 15")
    return (f"`s3o reconstruct --threads {args.threads} --midline-plane 15` on every clip with a fresh cache per "
            "run, evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the same "
            "clips without it. The prior is the limb-plane prior's (15 pixels per radian, the joint solve only) "
            "for the bones that have no mirror, the root excepted: their rotation out of the body's plane of "
            "symmetry costs, their bending in it does not.\n\n" + table + "\n")
