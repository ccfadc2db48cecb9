"""One evaluation of a bundle on a data folder: every metric the data has the truth for."""
import os
import time

import numpy as np

from . import metrics
from .errors import InputError
from .io import load_mask, read_bundle, read_data, read_frame
from .motion import bone_jumps, flow_agreement
from .raster import rasterize
from .surface import folded_fraction


def evaluate(bundle_path, data_path, zero=False, pictures=None, samples=2000, seed=0, frame_aligned=False,
             flow=True):
    """Returns the result object `scripts/evaluate --json` prints.

    Keys: "data", "frames", "PCK-T" (percent; None without keypoints), "pairs_keypoints",
    "PCK-T_per_keypoint" (metrics.pck_t_per_keypoint), "PCK-T_by_distance"
    (metrics.pck_t_by_distance), "mIoU", "IoU_min", "IoU_per_frame", "mask_pieces_per_frame"
    (metrics.mask_pieces of each true mask), "frames_whole_mask" and "mIoU_whole_mask" (the
    frames whose true mask is in one piece; None when none is) and, where groundtruth/ has the
    truth, "Chamfer" and "F@2%" (percent of the true bounding-box diagonal),
    "alignment_scale", and for a true skeleton "CD-J2J" (fraction of the body length),
    "true_joint_error" ({joint name of skeleton.json: its mean distance to the nearest
    predicted joint, fraction of the body length}), "joints", "joints_true", "bones",
    "bones_true", and where the true bones name the legs (leg_<name>_<k>) "leg_bones" (bones of
    the predicted skeleton per true leg, metrics.leg_bones) and "leg_tip_error" (its foot tip's
    mean distance, fraction of the body length). zero: the no-motion baseline, needing no
    bundle (its "mIoU" is that of the first frame's mask held still). frame_aligned: also
    "Chamfer_frame_aligned", "F@2%_frame_aligned" and its per-frame list, each frame aligned
    on its own (metrics.frame_aligned_fscore; about one more pass of the Chamfer's time), and
    with a true skeleton "CD-J2J_frame_aligned", the joints under those same alignments: the
    articulation without where the model stands in each frame. flow (with a bundle, where the
    data has its frames): "flow_error", "flow_error_per_pair" and "flow_magnitude" (original
    pixels: how far the posed surface lands from where the footage's optical flow carries it,
    motion.flow_agreement); with bone transforms always "bone_jumps", "bone_steps" and
    "bone_jump_frames" (motion.bone_jumps); with canonical vertices "folded_edges" (percent of the
    rest shape's interior edges whose faces turn more than 90 degrees apart, surface.folded_fraction:
    the creases an animator would see on the mesh)."""
    t0 = time.monotonic()
    data = read_data(data_path)
    W, H = data.size
    T = data.num_frames
    masks = {}

    def mask(i):
        if i not in masks:
            m = load_mask(data.mask_path(i))
            if m.shape != (H, W):
                raise InputError(f"mask {data.mask_path(i)} is {m.shape[1]}x{m.shape[0]}, the first mask is {W}x{H}.")
            masks[i] = m
        return masks[i]

    out = {"data": os.path.basename(os.path.normpath(data_path)), "frames": T, "mode": "zero" if zero else "bundle"}
    ann_frames = {a["frame"] for a in data.annotations}
    rasters = {}
    sil = {}
    b = None
    if zero:
        ious = [metrics.iou(mask(0), mask(t)) for t in range(T)]
    else:
        b = read_bundle(bundle_path)
        if b.num_frames != T:
            raise InputError(f"{os.path.join(bundle_path, 'posed_vertices.npy')} has {b.num_frames} frames, "
                             f"{os.path.join(data_path, 'masks')} has {T} masks.")
        size = b.meta.get("image_size")
        if isinstance(size, list) and len(size) == 2 and tuple(size) != (W, H):
            raise InputError(f"{os.path.join(bundle_path, 'reconstruction.json')} says image_size {size}, "
                             f"the masks of {data_path} are {W}x{H}.")
        ious = []
        flow = flow and data.frames is not None and T > 1  # the footage to judge the motion against
        seen = []  # the vertices of the rendered faces, per frame, for the flow agreement
        for t in range(T):
            fid, bary, _ = rasterize(b.posed_vertices[t], b.faces, b.intrinsics[t], W, H)
            if flow:
                seen.append(np.unique(b.faces[fid[fid >= 0]]))
            if t in ann_frames:
                rasters[t] = (fid, bary)
            if pictures:
                sil[t] = fid >= 0
            ious.append(metrics.iou(fid >= 0, mask(t)))
    out["mIoU"] = float(np.mean(ious))
    out["IoU_min"] = float(np.min(ious))
    out["IoU_per_frame"] = [float(x) for x in ious]
    pieces = [metrics.mask_pieces(mask(t)) for t in range(T)]
    whole = [t for t in range(T) if pieces[t] == 1]
    out["mask_pieces_per_frame"] = pieces
    out["frames_whole_mask"] = len(whole)
    out["mIoU_whole_mask"] = float(np.mean([ious[t] for t in whole])) if whole else None
    pck = None
    if data.annotations:
        pck = metrics.pck_t(data.annotations, lambda i: float(mask(i).sum()),
                            None if zero else b.posed_vertices, None if zero else b.faces,
                            None if zero else b.intrinsics, rasters.__getitem__, zero=zero)
        out["PCK-T"] = pck["PCK-T"]
        out["pairs_keypoints"] = pck["pairs_keypoints"]
        out["PCK-T_per_keypoint"] = metrics.pck_t_per_keypoint(pck["transfers"])
        out["PCK-T_by_distance"] = metrics.pck_t_by_distance(pck["transfers"])
    else:
        out["PCK-T"] = None
        out["pairs_keypoints"] = 0
    gt = data.groundtruth
    sim = frame_sims = None
    if gt is not None and not zero:
        r = metrics.chamfer_fscore(b.posed_vertices, b.faces, gt.posed_vertices, gt.faces, samples=samples, seed=seed)
        sim = r.pop("alignment")
        out.update(r)
        out["alignment_scale"] = float(sim[0])
        if frame_aligned:
            each = metrics.frame_aligned_fscore(b.posed_vertices, b.faces, gt.posed_vertices, gt.faces,
                                                samples=samples, seed=seed)
            frame_sims = each.pop("alignments")
            out.update(each)
    if b is not None:
        if b.canonical_vertices is not None:
            out["folded_edges"] = 100.0 * folded_fraction(b.canonical_vertices, b.faces)
        out["bones"] = len(b.bones)
        if b.bone_transforms is not None:
            out.update(bone_jumps(b.bone_transforms))
        if flow:
            out.update(flow_agreement(b.posed_vertices, b.intrinsics, seen.__getitem__,
                                      lambda t: read_frame(data, t), lambda t: mask(t) > 0))
    if gt is not None and gt.joints is not None:
        sk = gt.skeleton or {}
        out["bones_true"] = len(sk.get("bones", [])) or None
        out["joints_true"] = int(gt.joints.shape[1])
        if not zero and b.bone_transforms is not None and b.bones:
            body = float(sk.get("body_length") or 0) or float(np.ptp(gt.posed_vertices[0], axis=0).max())
            pj = metrics.bundle_joints(b.bones, b.bone_transforms)
            out.update(metrics.skeleton_metrics(pj, gt.joints, body, sim))
            if frame_sims is not None:
                out["CD-J2J_frame_aligned"] = metrics.skeleton_metrics(pj, gt.joints, body, frame_sims)["CD-J2J"]
            names = sk.get("joints")
            if not (isinstance(names, list) and len(names) == gt.joints.shape[1]):
                names = [str(j) for j in range(gt.joints.shape[1])]
            out["true_joint_error"] = {str(n): e for n, e in zip(names, out["true_joint_error"])}
            legs = metrics.leg_bones(b.bones, b.bone_transforms, sk.get("bones", []), gt.joints, sim)
            if legs:
                out["leg_bones"] = {n: c for n, (c, _) in legs.items()}
                out["leg_tip_error"] = {n: (None if e is None else e / body) for n, (_, e) in legs.items()}
    if pictures:
        from .pictures import write_pictures
        out["pictures"] = write_pictures(pictures, data, b, sil, mask, pck)
    out["seconds"] = round(time.monotonic() - t0, 3)
    return out
