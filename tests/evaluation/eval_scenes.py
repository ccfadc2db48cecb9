"""Tiny scenes with known answers, built in numpy."""
import numpy as np

from s3o_eval import synthetic

W, H = 200, 120
K = np.array([[240.0, 0, 100.0], [0, 240.0, 60.0], [0, 0, 1.0]])
HALF = 15.0          # plate half side in pixels: area 900, PCK threshold 0.2 * 30 = 6 px


def plate_sequence(offsets, centre=(80.0, 60.0), depth=10.0, n=4):
    """A plate translating along x by `offsets` pixels: vertices (T, n*n, 3), faces."""
    Vs = []
    for o in offsets:
        V, F = synthetic.plate((centre[0] + o, centre[1]), HALF, K, depth, n)
        Vs.append(V)
    return np.stack(Vs), F


def plate_data(path, offsets):
    """Writes a data folder for the translating plate: masks from the rasteriser, every frame
    annotated with the plate's grid vertices (all visible). Returns (V, F)."""
    V, F = plate_sequence(offsets)
    masks = synthetic.render_masks(V, F, K, W, H)
    ann = []
    for t in range(len(offsets)):
        xy = (V[t] @ K.T)[:, :2] / V[t][:, 2:3]
        ann.append({"frame": t, "keypoints_xy": xy, "visible": np.ones(len(xy), bool)})
    synthetic.write_data(path, masks, ann)
    return V, F


def expected_static_pck(offsets, thr=0.2 * 2 * HALF):
    """PCK-T of a prediction that does not move: correct when the plate moved less than thr."""
    ok = [abs(a - b) < thr for i, a in enumerate(offsets) for j, b in enumerate(offsets) if i != j]
    return 100.0 * np.mean(ok)


def uv_sphere(r=1.0, nu=32, nv=16, centre=(0, 0, 0)):
    """Closed triangulated sphere: vertices, faces (counter-clockwise seen from outside)."""
    V = [(0, 0, r)]
    for i in range(1, nv):
        th = np.pi * i / nv
        for j in range(nu):
            ph = 2 * np.pi * j / nu
            V.append((r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)))
    V.append((0, 0, -r))
    V = np.array(V) + centre
    F = []
    ring = lambda i, j: 1 + (i - 1) * nu + j % nu
    for j in range(nu):
        F.append((0, ring(1, j), ring(1, j + 1)))
    for i in range(1, nv - 1):
        for j in range(nu):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            F += [(a, c, d), (a, d, b)]
    last = len(V) - 1
    for j in range(nu):
        F.append((last, ring(nv - 1, j + 1), ring(nv - 1, j)))
    return V, np.array(F)


def square(x0=0.0, y0=0.0, size=1.0, z=0.0, n=8):
    """A flat square grid in the plane z: vertices, faces."""
    g = np.linspace(0, size, n)
    X, Y = np.meshgrid(x0 + g, y0 + g)
    V = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], 1)
    F = []
    for r in range(n - 1):
        for c in range(n - 1):
            a, b, d, e = r * n + c, r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1
            F += [(a, b, e), (a, e, d)]
    return V, np.array(F)


def rotation(axis, deg):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(deg)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * Kx + (1 - np.cos(a)) * Kx @ Kx
