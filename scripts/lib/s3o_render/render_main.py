"""Blender-side main of scripts/render_groundtruth; run as
   blender -b --factory-startup --python-exit-code 1 --python render_main.py -- ARGS
(ARGS as scripts/render_groundtruth's, without --video, which the launcher handles).

Renders frames/%05d.png, then writes masks, keypoints, meta.json and groundtruth/ (README.md).
Prints progress lines starting with 's3o-render:'.
"""
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from s3o_render import blender_scene as bs  # noqa: E402
from s3o_render import camera as cam  # noqa: E402
from s3o_render import creature as cr  # noqa: E402
from s3o_render import groundtruth, meshseq, options  # noqa: E402
from s3o_render import textures as tx  # noqa: E402
from s3o_render.errors import SubjectError  # noqa: E402

FOCAL_OVER_WIDTH = 1.1   # focal length in pixels at the first frame, over the frame width


def log(msg):
    print(f"s3o-render: {msg}", flush=True)


def joint_ends(bones, tol=1e-6):
    """The joints: every bone's head and tail, a point shared by several (a child's head at its
    parent's tail) counted once, as the evaluator counts a bundle's joints. Returns a list of
    (bone index, 0 head | 1 tail), heads first."""
    out, pts = [], []
    for end in (0, 1):
        for j, b in enumerate(bones):
            p = b.head if end == 0 else b.tail
            if all(np.linalg.norm(p - q) > tol for q in pts):
                out.append((j, end))
                pts.append(p)
    return out


def skeleton_record(bones, rest_mesh):
    """skeleton.json: joints (names, parent joints, rest positions) and bones."""
    ends = joint_ends(bones)

    def joint_at(p):
        return next(i for i, (j, e) in enumerate(ends)
                    if np.linalg.norm((bones[j].head if e == 0 else bones[j].tail) - p) <= 1e-6)
    names, parents, rest = [], [], []
    for i, (j, e) in enumerate(ends):
        b = bones[j]
        names.append(b.name if e == 0 else f"{b.name}_tail")
        if e == 1:
            parents.append(joint_at(b.head))
        elif b.parent >= 0:
            parents.append(joint_at(bones[b.parent].head))
        else:
            parents.append(-1)
        rest.append((b.head if e == 0 else b.tail).tolist())
    rows = [{"name": b.name, "parent": b.parent, "head": b.head.tolist(), "tail": b.tail.tolist(),
             "head_joint": joint_at(b.head), "tail_joint": joint_at(b.tail)} for b in bones]
    ext = rest_mesh.max(0) - rest_mesh.min(0)
    return {"joints": names, "parents": parents, "rest_positions": rest, "bones": rows,
            "body_length": float(ext[0]),
            "space": "rest pose in world space (Blender axes: x forward, y left, z up), metres"}


def joint_positions(ends, bones):
    """(J, 3) posed joints in the order of skeleton_record, from (B, 2, 3) posed heads and tails."""
    return np.array([ends[j, e] for j, e in joint_ends(bones)])


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    try:
        a = options.parse(argv, prog="render_main.py")
    except options.OptionsError as e:
        print(f"render_groundtruth: {e}", file=sys.stderr)
        sys.exit(2)
    t_start = time.monotonic()
    W, H, T = a.width, a.height, a.frames
    os.makedirs(os.path.join(a.out, "frames"), exist_ok=True)
    scene = bs.empty_scene(W, H, a.fps, a.engine_id, a.alpha, a.background)
    scene.frame_start, scene.frame_end = 1, T
    meta = {"render": {"subject": "creature" if a.subject == "creature" else os.path.basename(a.subject),
                       "seed": a.seed, "sweep_degrees": a.sweep, "zoom": a.zoom, "elevation_degrees": a.elevation,
                       "azimuth_degrees": a.azimuth, "engine": a.engine, "background": a.background,
                       "blender": bpy.app.version_string}}
    rig = bones = None
    if a.subject == "creature":
        p = cr.params_from_seed(a.seed)
        bones = cr.skeleton(p)
        ob, rig, V0, F, Wt = bs.build_creature(scene, p, bones, a.seed)
        R, trans = cr.walk_cycle(p, bones, np.arange(T) / a.fps)
        bs.animate_creature(rig, bones, R, trans)
        kp_names, kp_ids = cr.keypoint_vertices(V0, Wt, p, bones)
        lo, hi = V0.min(0), V0.max(0)
        targets = trans * [1, 1, 0] + 0.5 * (lo + hi)
        extent = float((hi - lo)[0])
        meta["source"] = f"S3O procedural creature, seed {a.seed}"
        meta["render"]["creature"] = p.to_dict()
        log(f"creature seed {a.seed}: {len(V0)} vertices, {len(F)} faces, {len(bones)} bones, "
            f"{p.leg_segments}-segment legs, {p.gait}")
    else:
        try:
            Vseq, F = meshseq.load(a.subject)
        except SubjectError as e:
            print(f"render_groundtruth: {e}", file=sys.stderr)
            sys.exit(2)
        order = [t % len(Vseq) for t in range(T)]
        V0 = Vseq[0]
        ob = bs.mesh_object(scene, "s3o_meshseq", V0, F, tx.box_uv(V0, F, tile=0.25 * np.ptp(V0[:, 0])),
                            bs.textured_material("s3o_meshseq_material", tx.coat(a.seed, 0.07 + 0.1 * (a.seed % 7))))
        kp_names, kp_ids = meshseq.keypoint_vertices(V0)
        targets = meshseq.smooth_targets(Vseq, order)
        lo, hi = Vseq.min((0, 1)), Vseq.max((0, 1))
        extent = float((hi - lo)[0])
        meta["source"] = f"mesh sequence {os.path.basename(a.subject)} ({len(Vseq)} frames, looped)"
        log(f"mesh sequence: {len(Vseq)} frames, {Vseq.shape[1]} vertices, {len(F)} faces")
    if a.background == "ground":
        mid = 0.5 * (targets[0] + targets[-1])
        bs.add_ground(scene, mid, size=300.0 + float(np.ptp(targets[:, 0])), seed=a.seed)
    camera = bs.add_camera(scene)
    f0 = FOCAL_OVER_WIDTH * W
    focal = cam.focal_lengths(f0, a.zoom, T)
    dist = cam.framing_distance(extent, f0, W, H)
    C2W = cam.orbit(targets, dist, a.sweep, a.elevation, a.azimuth)
    K = np.stack([cam.intrinsics(f, W, H) for f in focal])
    E = np.stack([cam.opencv_extrinsics(M) for M in C2W])
    V_world = np.zeros((T, len(V0), 3))
    joints_world = G_world = None
    if rig is not None:
        joints_world = np.zeros((T, len(joint_ends(bones)), 3))
        G_world = np.zeros((T, len(bones), 4, 4))
    t_render = time.monotonic()
    for t in range(T):
        scene.frame_set(t + 1)
        if rig is None:
            bs.set_mesh_vertices(ob, Vseq[order[t]])
        bs.set_camera(camera, C2W[t], focal[t], W)
        if a.blend:
            bs.keyframe_camera(camera, t + 1)
        scene.render.filepath = os.path.join(os.path.abspath(a.out), "frames", f"{t:05d}.png")
        bpy.ops.render.render(write_still=True)
        if not os.path.exists(scene.render.filepath):
            raise RuntimeError(f"Blender did not write {scene.render.filepath}")
        V_world[t] = bs.evaluated_world_vertices(ob)
        if rig is not None:
            G_world[t], ends = bs.bone_world_transforms(rig, bones)
            joints_world[t] = joint_positions(ends, bones)
        if t % 10 == 0 or t == T - 1:
            log(f"frame {t + 1}/{T}")
    render_s = time.monotonic() - t_render
    to_cam = lambda X, t: X @ E[t, :3, :3].T + E[t, :3, 3]
    V_cam = np.stack([to_cam(V_world[t], t) for t in range(T)])
    joints = skeleton = None
    extras = {}
    if rig is not None:
        joints = np.stack([to_cam(joints_world[t], t) for t in range(T)])
        skeleton = skeleton_record(bones, V0)
        extras = {"canonical_vertices": V0.astype(np.float32), "skin_weights": Wt.astype(np.float32),
                  "bone_transforms": np.einsum("tij,tbjk->tbik", E, G_world).astype(np.float32)}
    meta["render"]["frames_seconds"] = round(render_s, 3)
    groundtruth.write(a.out, K, E, V_cam, F, kp_names, kp_ids, a.fps, dict(meta, resolution=[W, H]),
                      a.keypoint_every, joints, skeleton, extras, log=log)
    total = time.monotonic() - t_start
    with open(os.path.join(a.out, "meta.json")) as f:
        m = json.load(f)
    m["render"]["seconds"] = round(total, 3)
    with open(os.path.join(a.out, "meta.json"), "w") as f:
        json.dump(m, f, indent=1)
    if a.blend:
        bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(a.blend), compress=True)
        if not os.path.exists(os.path.abspath(a.blend)):
            raise RuntimeError(f"Blender did not write {a.blend}")
    log(f"done: {T} frames at {W}x{H} in {total:.1f} s (rendering {render_s:.1f} s)")


main()
