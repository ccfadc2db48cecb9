"""scripts/evaluate BUNDLE DATA_DIR [--json] [--zero] [--pictures DIR] [--frame-aligned]"""
import argparse
import json
import sys

from .errors import InputError
from .motion import JUMP_DEGREES

USAGE = """Evaluate a reconstruction bundle on a data folder (DAVIS layout, optionally with the
groundtruth/ folder of scripts/render_groundtruth): PCK-T and silhouette IoU always, the
model's motion against the footage's optical flow and its bone jumps, Chamfer and F@2% where
there is a true mesh, CD-J2J and joint counts where there is a true skeleton."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(f"{message} (usage: scripts/evaluate BUNDLE DATA_DIR [--json] [--zero] [--pictures DIR] [--frame-aligned]).")


def _fmt(v, digits=1):
    return "-" if v is None else (f"{v:.{digits}f}" if isinstance(v, float) else str(v))


def main(argv=None):
    p = _Parser(prog="scripts/evaluate", description=USAGE)
    p.add_argument("bundle", help="bundle folder (ignored with --zero)")
    p.add_argument("data", help="data folder: masks/, keypoints.json, meta.json, groundtruth/")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--zero", action="store_true", help="the no-motion baseline: keypoints stay where they were")
    p.add_argument("--pictures", metavar="DIR", help="write overlays of chosen frames to DIR")
    p.add_argument("--samples", type=int, default=2000, help="surface samples per mesh and frame for Chamfer/F")
    p.add_argument("--frame-aligned", action="store_true",
                   help="also Chamfer and F@2%% with each frame aligned on its own: the posed shape "
                        "without where the model stands (slower)")
    try:
        a = p.parse_args(argv)
        if a.samples < 10:
            raise InputError("--samples must be at least 10.")
        from .evaluation import evaluate
        out = evaluate(a.bundle, a.data, zero=a.zero, pictures=a.pictures, samples=a.samples,
                       frame_aligned=a.frame_aligned)
    except InputError as e:
        print(f"evaluate: {e}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(out))
    else:
        lines = [f"{out['data']}: {out['frames']} frames ({out['mode']})",
                 f"  PCK-T   {_fmt(out.get('PCK-T'))} % over {out['pairs_keypoints']} keypoint transfers",
                 f"  mIoU    {_fmt(out.get('mIoU'), 3)} (worst frame {_fmt(out.get('IoU_min'), 3)})"]
        if out["frames_whole_mask"] < out["frames"]:
            lines[-1] += (f"; {_fmt(out['mIoU_whole_mask'], 3)} over the {out['frames_whole_mask']} frames "
                          f"whose true mask is in one piece")
        per = out.get("PCK-T_per_keypoint") or {}
        if per:
            worst = sorted(per.items(), key=lambda kv: (kv[1]["PCK-T"], int(kv[0])))[:5]
            lines.insert(2, "  worst keypoints " + ", ".join(f"{k} {v['PCK-T']:.0f} %" for k, v in worst))
        bands = out.get("PCK-T_by_distance") or {}
        if bands:
            lines.insert(3, "  frames apart " + ", ".join(f"{k} {v['PCK-T']:.0f} %" for k, v in bands.items()))
        if out.get("flow_error") is not None:
            per = out["flow_error_per_pair"]
            worst = sorted((e, t) for t, e in enumerate(per) if e is not None)[::-1][:3]
            lines.append(f"  flow    the surface lands {_fmt(out['flow_error'], 2)} px from the footage's flow "
                         f"(median over {sum(e is not None for e in per)} frame pairs; the flow moves "
                         f"{_fmt(out['flow_magnitude'], 2)} px); worst "
                         + ", ".join(f"{t}>{t + 1} {e:.1f}" for e, t in worst))
        if "bone_jumps" in out:
            lines.append(f"  jumps   {out['bone_jumps']} of {out['bone_steps']} bone steps turn over "
                         f"{JUMP_DEGREES:.0f} degrees in one frame")
        if "folded_edges" in out:
            lines.append(f"  mesh    {_fmt(out['folded_edges'], 1)} % of the rest shape's edges fold over "
                         f"90 degrees")
        if "Chamfer" in out:
            lines.append(f"  Chamfer {_fmt(out['Chamfer'], 2)} % of the true bounding-box diagonal, "
                         f"F@2% {_fmt(out['F@2%'])} % (scale {out['alignment_scale']:.3g})")
        if "F@2%_frame_aligned" in out:
            lines.append(f"  each frame aligned on its own: Chamfer {_fmt(out['Chamfer_frame_aligned'], 2)} %, "
                         f"F@2% {_fmt(out['F@2%_frame_aligned'])} %")
        if "CD-J2J" in out:
            lines.append(f"  CD-J2J  {_fmt(out['CD-J2J'], 3)} of the body length; joints {out['joints']} "
                         f"(true {out['joints_true']}), bones {out.get('bones')} (true {out.get('bones_true')})")
            if "CD-J2J_frame_aligned" in out:
                lines.append(f"  CD-J2J each frame aligned on its own: {_fmt(out['CD-J2J_frame_aligned'], 3)}")
            far = sorted(out.get("true_joint_error", {}).items(), key=lambda kv: -kv[1])[:3]
            if far:
                lines.append("  farthest true joints " + ", ".join(f"{n} {e:.3f}" for n, e in far))
        if out.get("leg_bones"):
            legs = []
            for n, c in out["leg_bones"].items():
                e = out["leg_tip_error"][n]
                legs.append(f"{n} {c} bone{'s' if c != 1 else ''}" + ("" if e is None else f" (tip off by {e:.3f})"))
            lines.append("  legs    " + ", ".join(legs))
        if out.get("pictures"):
            lines.append(f"  pictures: {', '.join(out['pictures'])}")
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
