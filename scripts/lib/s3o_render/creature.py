"""The built-in quadruped, as numbers (numpy only; the Blender side builds it from these).

World axes as Blender's: x forward (the creature faces +x), y to its left, z up; metres; the
ground at z = 0. A seed draws the proportions (body, neck, head, tail, legs of two or three
segments) and the gait (walk or trot, stride, frequency); seed 0 is a medium dog-like one.

- params_from_seed(seed) -> CreatureParams
- skeleton(p) -> list of Bone (name, parent index, rest head and tail, radius at each end)
- blobs(p, bones) -> metaball balls and ellipsoids whose union is the body
- skin_weights(V, bones) -> (N, B) weights, top 4 per vertex
- walk_cycle(p, bones, times) -> per-frame rotations of each bone relative to its parent (in
  world axes, about its rest head) and the root's translation
- keypoint_vertices(V, W, p, bones) -> names and vertex ids of paws, knees, nose, ears, tail tip
"""
import math
from dataclasses import asdict, dataclass, field

import numpy as np

LEGS = ("fl", "fr", "hl", "hr")   # front/hind, left/right


@dataclass
class CreatureParams:
    seed: int = 0
    body_length: float = 1.0       # hips to shoulders
    body_radius: float = 0.2
    chest_ratio: float = 1.05      # chest radius / body radius
    hip_ratio: float = 0.95
    leg_segments: int = 3
    leg_length: float = 0.75       # hind leg, hip joint to paw
    front_ratio: float = 0.95      # front leg length / hind leg length
    leg_radius: float = 0.075
    leg_spread: float = 0.55       # half-distance between left and right legs / body radius
    neck_length: float = 0.45
    neck_angle: float = 45.0       # degrees above horizontal
    neck_radius: float = 0.1
    head_length: float = 0.32
    head_radius: float = 0.1
    ear_size: float = 0.05
    tail_length: float = 0.6
    tail_radius: float = 0.045
    tail_droop: float = 35.0       # degrees below horizontal at the root
    gait: str = "walk"             # walk: one leg at a time; trot: diagonal pairs
    stride: float = 24.0           # degrees the upper leg swings each way
    knee_flex: float = 40.0        # degrees the middle joint folds in the swing
    frequency: float = 1.4         # gait cycles per second
    bob: float = 0.015             # body rise and fall, metres
    tail_sway: float = 18.0        # degrees
    head_nod: float = 6.0          # degrees
    hue: float = 0.08              # coat hue in [0, 1)
    extra: dict = field(default_factory=dict)

    def to_dict(self):
        return asdict(self)


def params_from_seed(seed):
    """Proportions and gait drawn from a seed (numpy's PCG64, so the same on every machine)."""
    if seed == 0:
        return CreatureParams(seed=0)
    r = np.random.default_rng(seed)
    u = lambda a, b: float(r.uniform(a, b))
    L = u(0.8, 1.3)
    br = L * u(0.15, 0.23)
    return CreatureParams(
        seed=seed, body_length=L, body_radius=br, chest_ratio=u(0.95, 1.2), hip_ratio=u(0.85, 1.05),
        leg_segments=int(r.choice([2, 3], p=[0.35, 0.65])), leg_length=L * u(0.55, 1.0),
        front_ratio=u(0.85, 1.1), leg_radius=br * u(0.3, 0.45), leg_spread=u(0.45, 0.65),
        neck_length=L * u(0.25, 0.75), neck_angle=u(25, 65), neck_radius=br * u(0.45, 0.65),
        head_length=L * u(0.22, 0.38), head_radius=br * u(0.4, 0.6), ear_size=br * u(0.18, 0.35),
        tail_length=L * u(0.3, 0.9), tail_radius=br * u(0.15, 0.3), tail_droop=u(15, 60),
        gait=str(r.choice(["walk", "trot"])), stride=u(16, 30), knee_flex=u(25, 50),
        frequency=u(1.0, 2.0), bob=L * u(0.005, 0.02), tail_sway=u(8, 28), head_nod=u(2, 10),
        hue=u(0.02, 0.15))


@dataclass
class Bone:
    name: str
    parent: int
    head: np.ndarray
    tail: np.ndarray
    r_head: float
    r_tail: float


def _dir(angle_deg_from_down, forward=1.0):
    """Unit vector in the x-z plane at an angle from straight down (positive towards +x)."""
    a = math.radians(angle_deg_from_down)
    return np.array([math.sin(a) * forward, 0.0, -math.cos(a)])


# rest angles (degrees from straight down, + = forward) of each leg segment
_LEG_ANGLES = {(2, "f"): (-6, 6), (2, "h"): (12, -12),
               (3, "f"): (-10, 4, 14), (3, "h"): (18, -28, 6)}
_LEG_SHARES = {(2, "f"): (0.52, 0.48), (2, "h"): (0.5, 0.5),
               (3, "f"): (0.42, 0.38, 0.2), (3, "h"): (0.38, 0.4, 0.22)}


def _leg_geometry(p, end):
    n = p.leg_segments
    length = p.leg_length * (p.front_ratio if end == "f" else 1.0)
    shares, angles = _LEG_SHARES[(n, end)], _LEG_ANGLES[(n, end)]
    segs = [length * s * _dir(a) for s, a in zip(shares, angles)]
    return segs, -sum(s[2] for s in segs)


def skeleton(p):
    """Bones in rest pose (parents before children). Root: 'body' from the hips to mid-back."""
    paw_r = 0.6 * p.leg_radius
    segs_h, drop_h = _leg_geometry(p, "h")
    segs_f, drop_f = _leg_geometry(p, "f")
    br = p.body_radius
    attach = 0.35 * br                                   # legs start inside the body
    hip = np.array([0.0, 0.0, drop_h + paw_r + attach])
    shoulder = np.array([p.body_length, 0.0, drop_f + paw_r + attach])
    mid = 0.5 * (hip + shoulder) + np.array([0, 0, 0.02 * p.body_length])
    bones = []

    def add(name, parent, head, tail, r0, r1):
        bones.append(Bone(name, parent, np.asarray(head, float), np.asarray(tail, float), float(r0), float(r1)))
        return len(bones) - 1

    body = add("body", -1, hip, mid, br * p.hip_ratio, br)
    chest = add("chest", body, mid, shoulder, br, br * p.chest_ratio)
    a = math.radians(p.neck_angle)
    nd = np.array([math.cos(a), 0, math.sin(a)])
    n0 = shoulder + nd * 0.15 * br
    n1 = n0 + nd * p.neck_length * 0.5
    n2 = n1 + nd * p.neck_length * 0.5
    neck0 = add("neck_0", chest, n0, n1, p.neck_radius * 1.3, p.neck_radius)
    neck1 = add("neck_1", neck0, n1, n2, p.neck_radius, p.neck_radius * 0.9)
    hd = np.array([math.cos(math.radians(-25)), 0, math.sin(math.radians(-25))])
    add("head", neck1, n2, n2 + hd * p.head_length, p.head_radius, p.head_radius * 0.45)
    parent, start = body, hip - np.array([0.6 * br * p.hip_ratio, 0, -0.2 * br])
    for k in range(3):
        ang = math.radians(-(p.tail_droop + 12 * k))
        d = np.array([-math.cos(ang), 0, math.sin(ang)])
        end = start + d * p.tail_length / 3
        parent = add(f"tail_{k}", parent, start, end,
                     p.tail_radius * (1 - 0.25 * k), p.tail_radius * (0.75 - 0.25 * k) + 0.01 * br)
        start = end
    for leg in LEGS:
        end, side = leg[0], (1.0 if leg[1] == "l" else -1.0)
        segs = segs_f if end == "f" else segs_h
        root = shoulder if end == "f" else hip
        head = root + np.array([-0.05 * p.body_length if end == "f" else 0.05 * p.body_length,
                                side * p.leg_spread * br, -attach])
        parent = chest if end == "f" else body
        n = len(segs)
        for k, s in enumerate(segs):
            f0, f1 = k / n, (k + 1) / n
            parent = add(f"leg_{leg}_{k}", parent, head, head + s,
                         p.leg_radius * (1 - 0.4 * f0), p.leg_radius * (1 - 0.4 * f1))
            head = head + s
    return bones


# A line of metaball balls of radius R, spaced about 0.22 R, has its surface at about 0.73 R
# (Blender's field 2 (1 - d^2/R^2)^3 summed, against the threshold 0.6); a lone ball at 0.57 R.
LINE_SURFACE = 0.73
BALL_SURFACE = 0.575


def blobs(p, bones):
    """Metaball elements (kind, centre (3,), radius, axis scales (3,) or None) whose union has
    each bone's radius at its ends, ears on the head and a paw at the end of each leg."""
    out = []
    for b in bones:
        seg = b.tail - b.head
        length = float(np.linalg.norm(seg))
        step = 0.3 * min(b.r_head, b.r_tail)
        n = max(2, int(math.ceil(length / max(step, 1e-4))) + 1)
        for i in range(n):
            a = i / (n - 1)
            out.append(("BALL", b.head + a * seg, (b.r_head * (1 - a) + b.r_tail * a) / LINE_SURFACE, None))
    by = {b.name: b for b in bones}
    for c in ear_centres(p, bones):   # ears: upright, flattened ellipsoids on top of the head
        out.append(("ELLIPSOID", c, p.ear_size / BALL_SURFACE, np.array([0.45, 0.3, 1.0])))
    for leg in LEGS:       # paws: flattened, a little forward
        last = by[f"leg_{leg}_{p.leg_segments - 1}"]
        c = last.tail + np.array([0.5 * last.r_tail, 0, 0.0])
        out.append(("ELLIPSOID", c, 1.5 * last.r_tail / BALL_SURFACE, np.array([1.0, 0.75, 0.55])))
    return out


def ear_centres(p, bones):
    head = next(b for b in bones if b.name == "head")
    return [head.head + np.array([0.05 * p.head_length, s * 0.55 * p.head_radius, 0.8 * p.head_radius + 0.8 * p.ear_size])
            for s in (1, -1)]


def segment_distances(V, bones):
    """(N, B) distance of each vertex to each bone segment, and (N, B) the bone's radius at the
    nearest point."""
    V = np.asarray(V, float)
    D = np.zeros((len(V), len(bones)))
    R = np.zeros_like(D)
    for j, b in enumerate(bones):
        s = b.tail - b.head
        t = np.clip(((V - b.head) @ s) / max(float(s @ s), 1e-12), 0, 1)
        D[:, j] = np.linalg.norm(V - (b.head + t[:, None] * s), axis=1)
        R[:, j] = b.r_head * (1 - t) + b.r_tail * t
    return D, R


def skin_weights(V, bones, top=4, power=8.0):
    """Skinning weights (N, B): inverse distance to each bone segment, measured in units of the
    bone's radius there (so a thin limb does not lose its surface to the thick body), to a high
    power so that each vertex follows mostly its own bone and blends near joints; the top `top`
    bones per vertex, rows summing to 1."""
    D, R = segment_distances(V, bones)
    e = np.maximum(D / np.maximum(R, 1e-6), 1e-3)
    w = e.min(1, keepdims=True) / e
    w = w ** power
    if top < w.shape[1]:
        cut = np.partition(w, -top, axis=1)[:, -top][:, None]
        w = np.where(w >= cut, w, 0.0)
    w[w < 1e-4] = 0.0
    return w / w.sum(1, keepdims=True)


def _rot(axis, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


_PHASE = {"walk": {"hl": 0.0, "fl": 0.25, "hr": 0.5, "fr": 0.75},
          "trot": {"fl": 0.0, "hr": 0.0, "fr": 0.5, "hl": 0.5}}


def stride_speed(p):
    """Forward speed (m/s) that roughly matches the feet's backward sweep in stance."""
    return 2.0 * p.leg_length * math.sin(math.radians(p.stride)) * p.frequency * 0.9


def walk_cycle(p, bones, times):
    """Pose per time (seconds): rotations (T, B, 3, 3), each bone's rotation relative to its
    parent in world axes about its rest head, and the root's translation (T, 3).

    A rotation by +a about +y swings a downward limb backwards, so a leg's upper segment follows
    -stride*sin(phase) (forward while the foot is in the air) and its middle joint folds while
    it swings forward."""
    times = np.asarray(times, float)
    names = [b.name for b in bones]
    R = np.tile(np.eye(3), (len(times), len(bones), 1, 1))
    trans = np.zeros((len(times), 3))
    v = stride_speed(p)
    for ti, t in enumerate(times):
        ph = 2 * math.pi * p.frequency * t
        trans[ti] = [v * t, 0.0, p.bob * math.sin(2 * ph)]
        R[ti, names.index("body")] = _rot("x", 2.0 * math.sin(ph)) @ _rot("y", 1.5 * math.sin(2 * ph))
        R[ti, names.index("neck_0")] = _rot("y", p.head_nod * math.sin(2 * ph + 0.8))
        R[ti, names.index("head")] = _rot("z", 4.0 * math.sin(ph)) @ _rot("y", -0.5 * p.head_nod * math.sin(2 * ph))
        for k in range(3):
            R[ti, names.index(f"tail_{k}")] = (_rot("z", p.tail_sway * math.sin(ph - 0.7 * k))
                                               @ _rot("y", 4.0 * math.sin(2 * ph - 0.5 * k)))
        for leg in LEGS:
            phl = ph + 2 * math.pi * _PHASE[p.gait][leg]
            swing = -p.stride * math.sin(phl)
            # folding while the foot travels forward (the swing: d(swing)/dt > 0, cos(phl) < 0)
            fold = p.knee_flex * max(0.0, -math.cos(phl)) ** 1.5
            R[ti, names.index(f"leg_{leg}_0")] = _rot("y", swing - 0.3 * fold)
            R[ti, names.index(f"leg_{leg}_1")] = _rot("y", fold if leg[0] == "f" else -fold)
            if p.leg_segments == 3:
                R[ti, names.index(f"leg_{leg}_2")] = _rot("y", -0.6 * fold if leg[0] == "f" else 0.8 * fold)
    return R, trans


def forward_kinematics(bones, R, trans):
    """World transforms (T, B, 4, 4) of each bone from walk_cycle's output: a child rotates
    about its rest head after its parent's motion, so joints never come apart."""
    T, B = R.shape[:2]
    G = np.tile(np.eye(4), (T, B, 1, 1))
    for t in range(T):
        for j, b in enumerate(bones):
            L = np.eye(4)
            L[:3, :3] = R[t, j]
            L[:3, 3] = b.head - R[t, j] @ b.head
            G[t, j] = (G[t, b.parent] if b.parent >= 0 else _translation(trans[t])) @ L
    return G


def _translation(v):
    M = np.eye(4)
    M[:3, 3] = v
    return M


def keypoint_vertices(V, W, p, bones):
    """Vertex ids of the annotated points: paws and knees (BADJA's 'knee' for the middle joint),
    nose, ears, tail tip. V (N, 3) rest vertices, W (N, B) weights. Returns (names, ids)."""
    names, ids = [], []
    owner = W.argmax(1)
    idx = {b.name: j for j, b in enumerate(bones)}
    for leg in LEGS:
        last = idx[f"leg_{leg}_{p.leg_segments - 1}"]
        cand = np.nonzero(owner == last)[0]
        # the toe: the foremost point of the paw's lower half (a sole point is mostly hidden)
        low = cand[V[cand, 2] <= np.median(V[cand, 2])]
        k = low[(V[low, 0] - 0.5 * V[low, 2]).argmax()]
        names.append(f"paw_{leg}")
        ids.append(int(k))
    for leg in LEGS:
        b = bones[idx[f"leg_{leg}_1"]]
        side = 1.0 if leg[1] == "l" else -1.0
        target = b.head + np.array([0, side * 1.2 * b.r_head, 0])   # the outer side of the joint
        names.append(f"knee_{leg}")
        ids.append(int(np.linalg.norm(V - target, axis=1).argmin()))
    head = idx["head"]
    cand = np.nonzero(owner == head)[0]
    names.append("nose")
    ids.append(int(cand[(V[cand] @ np.array([1.0, 0, -0.2])).argmax()]))
    for nm, c in zip(("ear_l", "ear_r"), ear_centres(p, bones)):
        near = np.nonzero(np.linalg.norm(V - c, axis=1) < 2 * p.ear_size)[0]
        if len(near) == 0:
            near = np.array([np.linalg.norm(V - c, axis=1).argmin()])
        names.append(nm)
        ids.append(int(near[V[near, 2].argmax()]))
    tip = bones[idx["tail_2"]]
    names.append("tail_tip")
    ids.append(int(np.linalg.norm(V - tip.tail - (tip.tail - tip.head) * 0.5, axis=1).argmin()))
    return names, ids
