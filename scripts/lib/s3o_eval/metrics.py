"""The paper's metrics, as functions of arrays (numpy only).

- PCK-T (paper Table 2, the LASR/BADJA protocol), exactly as ../shared/tools/pckt.py computes it.
- Silhouette IoU per frame.
- Chamfer distance and F-score at 2% (the paper's AMA table) after the one similarity transform
  that best aligns the whole sequence; both relative to the diagonal of the true mesh's
  bounding box. Optionally the same with each frame aligned on its own (the posed shape alone).
- Skeleton: joint and bone counts, CD-J2J (mean distance from each true joint to the nearest
  predicted joint and back) as a fraction of the body's length, and the bones of each leg.
"""
import re

import numpy as np

from .errors import InputError
from .raster import project
from .surface import face_normals, knn, point_to_surface, sample_surface, umeyama

PCK_FACTOR = 0.2      # correct within 0.2 * sqrt(reference mask area)
F_THRESHOLD = 0.02    # F-score threshold, fraction of the true bounding-box diagonal


# ---------------------------------------------------------------------------------------------
# PCK-T

def snap_to_surface(ref_xy, fid, bary):
    """Nearest rendered foreground pixel centre to each point, as the reference evaluator picks
    it (first in row-major order among equal distances).

    ref_xy (K, 2) pixels, fid (H, W), bary (H, W, 3). Returns faces (K,) and barycentrics
    (K, 3), or None when nothing is rendered."""
    ys, xs = np.nonzero(fid >= 0)
    if len(xs) == 0 or len(ref_xy) == 0:
        return None
    out_f = np.zeros(len(ref_xy), np.int64)
    out_b = np.zeros((len(ref_xy), 3))
    step = max(1, (1 << 23) // len(xs))   # keep the (K, pixels) distance block bounded
    for s in range(0, len(ref_xy), step):
        r = ref_xy[s:s + step]
        d = (xs[None, :] + 0.5 - r[:, 0:1]) ** 2 + (ys[None, :] + 0.5 - r[:, 1:2]) ** 2
        n = d.argmin(1)
        out_f[s:s + step] = fid[ys[n], xs[n]]
        out_b[s:s + step] = bary[ys[n], xs[n]]
    return out_f, out_b


def pck_t(annotations, mask_area, V=None, F=None, K=None, raster_of=None, zero=False):
    """Percentage of correct keypoint transfer over every ordered pair of annotated frames.

    annotations: list of {"frame", "keypoints_xy" (K, 2), "visible" (K,)}.
    mask_area(i): area in pixels of the true mask of frame i.
    V (T, N, 3), F (M, 3), K (T, 3, 3): the reconstruction; raster_of(i) -> (fid, bary) of
    frame i. zero: predict every keypoint where it was in the reference frame (no motion).
    Returns {"PCK-T": percent or None, "pairs_keypoints": count, "transfers": list of
    (i, j, k, pred_xy, target_xy, correct)}.
    """
    correct, transfers = [], []
    for a in annotations:
        i = a["frame"]
        ref = np.asarray(a["keypoints_xy"], np.float64)
        va = np.asarray(a["visible"], bool)
        thr = PCK_FACTOR * np.sqrt(mask_area(i))
        ks = np.nonzero(va)[0]
        snap = None
        if not zero and len(ks):
            fid, bary = raster_of(i)
            snap = snap_to_surface(ref[ks], fid, bary)
            if snap is not None:
                f, bc = snap
                pi = project(V[i][F[f]].reshape(-1, 3), K[i])[0].reshape(-1, 3, 2)
                src = np.einsum("kc,kcd->kd", bc, pi)
        for b in annotations:
            j = b["frame"]
            if j == i:
                continue
            tar = np.asarray(b["keypoints_xy"], np.float64)
            vis = va & np.asarray(b["visible"], bool)
            pred = ref.copy()
            if snap is not None:
                pj = project(V[j][F[f]].reshape(-1, 3), K[j])[0].reshape(-1, 3, 2)
                pred[ks] = ref[ks] + (np.einsum("kc,kcd->kd", bc, pj) - src)
            with np.errstate(invalid="ignore"):
                err = np.linalg.norm(pred - tar, axis=1)
            ok = err < thr
            correct.extend(ok[vis].tolist())
            for k in np.nonzero(vis)[0]:
                transfers.append((i, j, int(k), pred[k], tar[k], bool(ok[k])))
    return {"PCK-T": 100.0 * float(np.mean(correct)) if correct else None,
            "pairs_keypoints": len(correct), "transfers": transfers}


PCK_DISTANCE_BANDS = ((1, 5), (6, 15), (16, 30), (31, None))  # frames apart, inclusive


def pck_t_by_distance(transfers, bands=PCK_DISTANCE_BANDS):
    """PCK-T of the transfers between frames i and j, by how far apart they are (|i - j| in
    each band (lo, hi), hi None for no end), to tell a reconstruction that loses the subject
    from one annotated frame to the next (low in the first band) from one that only drifts
    over long spans: {"1-5": {"PCK-T": percent, "pairs": count}, ..., "31+": ...}, only the
    bands that have transfers, in band order. transfers as pck_t's."""
    out = {}
    for lo, hi in bands:
        ok = [c for i, j, _, _, _, c in transfers if abs(i - j) >= lo and (hi is None or abs(i - j) <= hi)]
        if ok:
            out[f"{lo}-{hi}" if hi is not None else f"{lo}+"] = {"PCK-T": 100.0 * sum(ok) / len(ok), "pairs": len(ok)}
    return out


def pck_t_per_keypoint(transfers):
    """PCK-T of each keypoint index over its transfers (pck_t's "transfers"), to see which part
    of the body a change costs: {index (str, as JSON keys are): {"PCK-T": percent, "pairs":
    count}}, only the keypoints that were transferred, in index order."""
    counts = {}
    for _, _, k, _, _, ok in transfers:
        c = counts.setdefault(int(k), [0, 0])
        c[0] += bool(ok)
        c[1] += 1
    return {str(k): {"PCK-T": 100.0 * c[0] / c[1], "pairs": c[1]} for k, c in sorted(counts.items())}


# ---------------------------------------------------------------------------------------------
# Silhouettes

def iou(pred, gt):
    """IoU of two boolean masks; 1 when both are empty."""
    u = np.logical_or(pred, gt).sum()
    return float(np.logical_and(pred, gt).sum() / u) if u else 1.0


def mask_pieces(mask, min_fraction=0.01):
    """Pieces (8-connected) of a boolean mask that hold at least `min_fraction` of its area
    each: 1 for a subject seen whole, more where something in front of it (a post, a trunk)
    cuts it in two, 0 for an empty mask. A model of the whole subject cannot match a cut
    mask, so the evaluator reports the IoU of the frames in one piece apart."""
    import cv2  # as io.load_mask: only when needed
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    _, _, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    total = int(areas.sum())
    return int((areas >= min_fraction * total).sum()) if total else 0


# ---------------------------------------------------------------------------------------------
# 3D: similarity alignment, Chamfer, F-score

def apply_similarity(X, sim):
    s, R, t = sim
    return s * X @ R.T + t


def _rodrigues(w):
    th = float(np.linalg.norm(w))
    if th < 1e-15:
        return np.eye(3)
    k = w / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx


def _icp(P, PN, G, GN, sim, iterations):
    """Similarity ICP, point-to-plane, pairs in both directions within each frame.

    P, G: per-frame point lists (prediction in its own space, truth); PN, GN their normals.
    Each step linearises the residuals n . (x - q) in a small rotation, scale and translation
    about the moved points' centroid and solves the 7 x 7 least squares (Levenberg-damped).
    Returns (sim, mean point-to-point distance of the pairs)."""
    err = np.inf
    for _ in range(iterations):
        xs, qs, ns = [], [], []
        s, R, t = sim
        for p, pn, g, gn in zip(P, PN, G, GN):
            x = apply_similarity(p, sim)
            i, _ = knn(x, g, 1)
            j, _ = knn(g, x, 1)
            xs += [x, x[j[:, 0]]]
            qs += [g[i[:, 0]], g]
            ns += [gn[i[:, 0]], pn[j[:, 0]] @ R.T]
        x, q, n = np.concatenate(xs), np.concatenate(qs), np.concatenate(ns)
        err = float(np.linalg.norm(x - q, axis=1).mean())
        c = x.mean(0)
        d = x - c
        A = np.concatenate([np.cross(d, n), (n * d).sum(1, keepdims=True), n], 1)
        r = (n * (x - q)).sum(1)
        H = A.T @ A
        H += 1e-6 * np.trace(H) / 7 * np.eye(7)
        u = np.linalg.solve(H, -A.T @ r)
        dR, ds, dt = _rodrigues(u[:3]), 1.0 + u[3], u[4:]
        sim = (ds * s, dR @ R, ds * dR @ (t - c) + c + dt)
        scale = np.sqrt((d * d).sum(1).mean()) + 1e-300
        if np.linalg.norm(u[:3]) < 1e-7 and abs(u[3]) < 1e-7 and np.linalg.norm(dt) < 1e-7 * scale:
            break
    return sim, err


def align_sequence(pred_V, pred_F, gt_V, gt_F, frames=12, samples=800, iterations=60, seed=0):
    """The one similarity transform (s, R, t) taking the prediction onto the truth over the
    whole sequence (a single video cannot know scale).

    pred_V (T, N, 3), gt_V (T, M, 3), both camera space. With the same vertices and faces the
    vertex correspondences give it in closed form (Umeyama); otherwise it is found by ICP over
    even surface samples of up to `frames` frames (point-to-plane, pairs in both directions
    within each frame), started from a scaling about the camera centre (which keeps every
    projection, as a reconstruction that matches the images is ambiguous that way) and from
    matched centroids and spreads, keeping the better."""
    T = gt_V.shape[0]
    if pred_V.shape == gt_V.shape and pred_F.shape == gt_F.shape and np.array_equal(pred_F, gt_F):
        return umeyama(pred_V.reshape(-1, 3), gt_V.reshape(-1, 3))
    rng = np.random.default_rng(seed)
    sel = np.unique(np.linspace(0, T - 1, min(frames, T)).round().astype(int))
    P, PN, G, GN = [], [], [], []
    for t in sel:
        p, f = sample_surface(pred_V[t], pred_F, samples, rng)
        P.append(p)
        PN.append(face_normals(pred_V[t], pred_F, f))
        g, f = sample_surface(gt_V[t], gt_F, samples, rng)
        G.append(g)
        GN.append(face_normals(gt_V[t], gt_F, f))
    allP, allG = np.concatenate(P), np.concatenate(G)
    I = np.eye(3)
    zp, zg = np.abs(allP[:, 2]).mean(), np.abs(allG[:, 2]).mean()
    inits = [(zg / zp if zp > 1e-12 else 1.0, I, np.zeros(3))]
    rp = np.sqrt(((allP - allP.mean(0)) ** 2).sum(1).mean())
    rg = np.sqrt(((allG - allG.mean(0)) ** 2).sum(1).mean())
    s0 = rg / rp if rp > 1e-12 else 1.0
    inits.append((s0, I, allG.mean(0) - s0 * allP.mean(0)))
    best, best_err = inits[0], np.inf
    for sim in inits:
        sim, err = _icp(P, PN, G, GN, sim, iterations)
        if err < best_err:
            best, best_err = sim, err
    return best


def bbox_diagonal(V):
    return float(np.linalg.norm(V.max(0) - V.min(0))) if len(V) else 0.0


def chamfer_fscore(pred_V, pred_F, gt_V, gt_F, samples=2000, align=True, seed=0, sim=None):
    """Per-frame Chamfer distance and F-score at 2% between reconstructed and true meshes.

    pred_V (T, N, 3), pred_F (F, 3), gt_V (T, M, 3), gt_F (G, 3). Points are sampled evenly on
    both surfaces; each direction's distances are point-to-surface; Chamfer is the mean of the
    two directions' means; precision and recall count points within 2% of the diagonal; all
    relative to the true mesh's bounding-box diagonal in that frame.
    Returns {"Chamfer": mean percent of diagonal, "F@2%": mean percent, per-frame lists,
    "alignment": (s, R, t)}."""
    pred_V = np.asarray(pred_V, np.float64)
    gt_V = np.asarray(gt_V, np.float64)
    if sim is None:
        sim = align_sequence(pred_V, pred_F, gt_V, gt_F, seed=seed) if align else (1.0, np.eye(3), np.zeros(3))
    rng = np.random.default_rng(seed + 1)
    cds, fs, prec, rec = [], [], [], []
    for t in range(gt_V.shape[0]):
        Vp = apply_similarity(pred_V[t], sim)
        Vg = gt_V[t]
        diag = bbox_diagonal(Vg)
        if not diag > 0:
            raise InputError(f"groundtruth/posed_vertices.npy: the true mesh of frame {t} has no extent.")
        Sp, fp = sample_surface(Vp, pred_F, samples, rng)
        Sg, fg = sample_surface(Vg, gt_F, samples, rng)
        d_pg = point_to_surface(Sp, Vg, gt_F, Sg, fg) / diag   # prediction -> truth (accuracy)
        d_gp = point_to_surface(Sg, Vp, pred_F, Sp, fp) / diag  # truth -> prediction (completeness)
        cds.append(0.5 * (d_pg.mean() + d_gp.mean()))
        p = float((d_pg < F_THRESHOLD).mean())
        r = float((d_gp < F_THRESHOLD).mean())
        prec.append(p)
        rec.append(r)
        fs.append(2 * p * r / (p + r) if p + r > 0 else 0.0)
    return {"Chamfer": 100.0 * float(np.mean(cds)), "F@2%": 100.0 * float(np.mean(fs)),
            "precision@2%": 100.0 * float(np.mean(prec)), "recall@2%": 100.0 * float(np.mean(rec)),
            "Chamfer_per_frame": [100.0 * c for c in cds], "F@2%_per_frame": [100.0 * f for f in fs],
            "alignment": sim}


def frame_aligned_fscore(pred_V, pred_F, gt_V, gt_F, samples=2000, seed=0):
    """Chamfer and F@2% with each frame aligned on its own (a similarity per frame).

    The paper's figures (chamfer_fscore) align the whole sequence once, so they also count
    where the model stands, how large it is and how it turns from frame to frame. This one
    counts only each frame's posed shape: a model whose legs are right but whose placement
    drifts scores high here and low there. Shapes as chamfer_fscore. Returns
    {"Chamfer_frame_aligned", "F@2%_frame_aligned" (means, percent), "F@2%_frame_aligned_per_frame",
    "alignments" (each frame's similarity (s, R, t), for skeleton_metrics)}."""
    pred_V = np.asarray(pred_V, np.float64)
    gt_V = np.asarray(gt_V, np.float64)
    per = [chamfer_fscore(pred_V[t:t + 1], pred_F, gt_V[t:t + 1], gt_F, samples=samples, seed=seed)
           for t in range(gt_V.shape[0])]
    return {"Chamfer_frame_aligned": float(np.mean([r["Chamfer"] for r in per])),
            "F@2%_frame_aligned": float(np.mean([r["F@2%"] for r in per])),
            "F@2%_frame_aligned_per_frame": [r["F@2%"] for r in per],
            "alignments": [r["alignment"] for r in per]}


# ---------------------------------------------------------------------------------------------
# Skeleton

def bundle_joints(bones, G, merge=1e-3):
    """Joint positions per frame of a bundle's skeleton: every bone's head and tail carried
    through its transform, with points that coincide in canonical space (a child's head at its
    parent's tail) counted once.

    bones: reconstruction.json "bones"; G (T, B, 4, 4). Returns (T, J, 3)."""
    heads = np.array([b["head"] for b in bones], np.float64).reshape(-1, 3)
    tails = np.array([b["tail"] for b in bones], np.float64).reshape(-1, 3)
    pts = np.concatenate([heads, tails])
    owner = np.concatenate([np.arange(len(bones)), np.arange(len(bones))])
    extent = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.0
    keep = []
    for n in range(len(pts)):
        if all(np.linalg.norm(pts[n] - pts[m]) > merge * max(extent, 1e-12) for m in keep):
            keep.append(n)
    keep = np.array(keep, np.int64)
    ph = np.concatenate([pts[keep], np.ones((len(keep), 1))], 1)
    return np.einsum("tkij,kj->tki", G[:, owner[keep]], ph)[..., :3]


def skeleton_metrics(pred_joints, true_joints, body_length, sim=None):
    """CD-J2J per frame as a fraction of body_length, after the similarity `sim` (from the mesh
    alignment) is applied to the predicted joints; `sim` may also be a list of T similarities,
    one per frame (frame_aligned_fscore's "alignments"), which leaves out where the model
    stands, how it turns and how large it is in each frame, and keeps its articulation. pred (T, P, 3), true (T, J, 3).
    "true_joint_error" (J,): each true joint's mean distance over the frames to the nearest
    predicted joint, also a fraction of body_length."""
    if not body_length > 0:
        raise InputError("groundtruth/skeleton.json: body_length must be positive.")
    if pred_joints.shape[1] == 0:
        raise InputError("the bundle's skeleton has no joints.")
    if isinstance(sim, list):
        if len(sim) != pred_joints.shape[0]:
            raise InputError(f"{len(sim)} alignments for {pred_joints.shape[0]} frames of joints.")
        pred_joints = np.stack([apply_similarity(p, s) for p, s in zip(pred_joints, sim)])
    elif sim is not None:
        pred_joints = np.stack([apply_similarity(p, sim) for p in pred_joints])
    # d[t, j, p]: true joint j to predicted joint p in frame t. A frame's CD-J2J is the mean
    # distance from each true joint to the nearest predicted one and back, halved; each true
    # joint's own mean over the frames says where the true-to-predicted half comes from.
    d = np.linalg.norm(true_joints[:, :, None, :] - pred_joints[:, None, :, :], axis=3)
    per = 0.5 * (d.min(2).mean(1) + d.min(1).mean(1)) / body_length
    nearest = d.min(2).mean(0) / body_length
    return {"CD-J2J": float(np.mean(per)), "CD-J2J_per_frame": [float(x) for x in per],
            "true_joint_error": [float(x) for x in nearest],
            "joints": int(pred_joints.shape[1]), "joints_true": int(true_joints.shape[1])}


def _true_legs(true_bones):
    """The true skeleton's legs: {name: tail joint of the leg's last bone}, from bones named
    leg_<name>_<k> (scripts/render_groundtruth's creature). Empty when none is named so."""
    legs = {}
    for b in true_bones:
        m = re.fullmatch(r"leg_(.+)_(\d+)", str(b.get("name", "")))
        if m and "tail_joint" in b:
            k = int(m.group(2))
            if m.group(1) not in legs or k > legs[m.group(1)][0]:
                legs[m.group(1)] = (k, int(b["tail_joint"]))
    return {n: j for n, (k, j) in sorted(legs.items())}


def leg_bones(bones, G, true_bones, true_joints, sim=None):
    """How many bones the predicted skeleton gives each true leg (issue 6: "every leg with at
    least two bones"). Each true foot tip takes the predicted leaf bone whose tail is nearest to
    it on average over the frames (nearest pairs first, each leaf once); the leg's bones are that
    leaf and its ancestors up to the first that branches (its parent has other children).

    bones: reconstruction.json "bones"; G (T, B, 4, 4); true_bones: skeleton.json "bones";
    true_joints (T, J, 3); sim: the mesh alignment applied to the predicted joints. Returns
    {leg name: (bone count, mean foot-tip distance)}, a leg without a leaf left getting (0, None);
    {} when the truth names no legs."""
    legs = _true_legs(true_bones)
    if not legs or not bones:
        return {}
    parents = [int(b["parent"]) for b in bones]
    children = [0] * len(bones)
    for p in parents:
        if p >= 0:
            children[p] += 1
    leaves = [b for b in range(len(bones)) if children[b] == 0]
    tails = np.array([list(bones[b]["tail"]) + [1.0] for b in leaves], np.float64)
    posed = np.einsum("tkij,kj->tki", G[:, leaves], tails)[..., :3]          # (T, L, 3)
    if sim is not None:
        posed = np.stack([apply_similarity(p, sim) for p in posed])
    names = list(legs)
    tips = true_joints[:, [legs[n] for n in names]]                          # (T, N, 3)
    d = np.linalg.norm(tips[:, :, None] - posed[:, None], axis=3).mean(0)     # (N, L)
    out, used = {}, set()
    for flat in np.argsort(d, axis=None):
        n, l = divmod(int(flat), len(leaves))
        if names[n] in out or l in used:
            continue
        used.add(l)
        count, b = 1, leaves[l]
        while parents[b] >= 0 and children[parents[b]] == 1:
            b = parents[b]
            count += 1
        out[names[n]] = (count, float(d[n, l]))
    return {n: out.get(n, (0, None)) for n in names}
