"""scripts/evaluate against the reference evaluator ../shared/tools/pckt.py: agreement and speed."""
import json
import os
import subprocess
import sys
import time

from s3o_eval import synthetic
from s3o_eval.evaluation import evaluate

from ..clips import SHARED
from ..paper import NO_MOTION
from ..table import fmt, markdown

NAME = "evaluator"
TITLE = "Evaluator: scripts/evaluate against the reference pckt.py"
ORDER = 40
SEQUENCES = ("dog", "horsejump-high", "breakdance")


def _pckt(bundle, data, zero):
    cmd = [sys.executable, os.path.join(SHARED, "..", "tools", "pckt.py"), bundle, data, "--json"] + (["--zero"] if zero else [])
    t0 = time.monotonic()
    out = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    return out, time.monotonic() - t0


def run(args):
    rows = []
    for seq in SEQUENCES:
        data = os.path.join(SHARED, "davis", seq)
        if not os.path.isdir(data):
            rows.append([seq, "absent"] + ["—"] * 7)
            continue
        bundle = synthetic.fan_bundle(data, os.path.join(args.cache, "fan-bundles", seq))
        t0 = time.monotonic()
        ours = evaluate(bundle, data)
        t_ours = time.monotonic() - t0
        ref, t_ref = _pckt(bundle, data, False)
        z_ours = evaluate(None, data, zero=True)
        z_ref, _ = _pckt(bundle, data, True)
        rows.append([seq, f"{ours['PCK-T']:.2f} / {ref['PCK-T']:.2f}", f"{ours['mIoU']:.4f} / {ref['mIoU']:.4f}",
                     f"{t_ours:.1f} / {t_ref:.1f}", f"{z_ours['PCK-T']:.2f} / {z_ref['PCK-T']:.2f}",
                     fmt(NO_MOTION.get(seq)), ours["pairs_keypoints"]])
    table = markdown(["sequence", "PCK-T ours / pckt.py", "mIoU ours / pckt.py", "seconds ours / pckt.py",
                      "no-motion PCK-T ours / pckt.py", "no motion (data README)", "keypoint transfers"], rows)
    return f"""The bundle is a crude one made in numpy (`s3o_eval.synthetic.fan_bundle`: a dome over a polar
fan fitted to each mask, one topology for all frames), so that the figures are nontrivial.
Contract: PCK-T within 0.5 points of pckt.py, for a bundle and for `--zero`.

{table}

PCK-T agrees exactly: the vectorised rasteriser reproduces pckt.py's face ids and barycentrics
pixel for pixel. mIoU differs: pckt.py draws the silhouette with one `cv2.fillPoly` over all
projected triangles, which fills by the even-odd rule, so wherever two faces overlap (the
front and back of any closed mesh) the coverage cancels; on an open dome like this bundle's
the difference is small (it also samples pixel (x, y) at the point (x, y), half a pixel off
the bundle's convention), on a real closed reconstruction it is large (a cube keeps 11% of
its silhouette; see tests/evaluation/test_eval_reference_silhouette.py). Ours is the z-buffer
coverage, the same rasteriser PCK-T uses in both tools.
Our time includes the 3D metrics where there is truth (none here) and rasterising every frame
for the IoU; pckt.py rasterises only annotated frames with a per-face Python loop, which grows
with the mesh (0.1 s against 1.3 s per frame on the 16843-face horse)."""
