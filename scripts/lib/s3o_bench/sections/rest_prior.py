"""Benchmark section: the rest prior (`s3o reconstruct --rest-prior 4`, off by default) on every
clip, with the same measures as the reconstruction section, whose rows are the same clips with
the prior off. It shows what the prior trades: steadier limbs (shape and joints on the rendered
clips) against the fit on clips whose poses stray far from the canonical one."""
from ._variant import run_variant

NAME = "rest-prior"
TITLE = "The rest prior: every clip with `--rest-prior 4` (off by default; issues 5 and 6)"
ORDER = 35

WEIGHT = "4"


def run(args):
    table = run_variant(args, "rest-prior", ["--rest-prior", WEIGHT], "rest prior")
    return (f"`s3o reconstruct --threads {args.threads} --rest-prior {WEIGHT}` on every clip with a fresh cache "
            "per run, evaluated by `scripts/evaluate` as in the reconstruction section, whose table holds the "
            "same clips without the prior (the default). The prior holds each bone's rotation near the "
            "canonical pose in the joint solve, where the silhouette and the flow do not see it move (a leg "
            "turning towards the camera).\n\n" + table + "\n")
