"""The moving camera, as numbers (numpy only).

Blender's camera looks down its local -z with +y up; OpenCV's (the bundle's and the ground
truth's) looks down +z with y down. world -> OpenCV camera = diag(1, -1, -1, 1) @ inverse(the
Blender camera's matrix_world). Pixels: (0, 0) the top-left corner, centres at +0.5, so the
principal point of an unshifted Blender camera is (W/2, H/2) exactly.
"""
import math

import numpy as np

BLENDER_TO_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])
SENSOR_WIDTH_MM = 36.0


def look_at(eye, target, up=(0.0, 0.0, 1.0)):
    """Blender camera matrix_world (4, 4) at eye looking at target, horizon level."""
    eye = np.asarray(eye, float)
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    right = np.cross(f, up)
    if np.linalg.norm(right) < 1e-9:          # looking straight up or down
        right = np.cross(f, (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, f)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = right, cam_up, -f, eye
    return M


def orbit(targets, distance, sweep_deg, elevation_deg, azimuth_deg=0.0):
    """Camera matrices (T, 4, 4) circling the per-frame targets (T, 3).

    Azimuth 0 puts the camera on the subject's right (-y) looking at its flank; the azimuth
    moves linearly over the clip through `sweep_deg`, centred on `azimuth_deg`."""
    targets = np.asarray(targets, float)
    T = len(targets)
    out = np.zeros((T, 4, 4))
    el = math.radians(elevation_deg)
    for t in range(T):
        frac = t / (T - 1) - 0.5 if T > 1 else 0.0
        az = math.radians(azimuth_deg + sweep_deg * frac)
        d = np.array([math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)])
        out[t] = look_at(targets[t] + distance * d, targets[t])
    return out


def focal_lengths(f0_px, zoom, T):
    """Focal length in pixels per frame: geometric from f0 to f0 * zoom."""
    if T <= 1:
        return np.full(T, float(f0_px))
    return f0_px * zoom ** (np.arange(T) / (T - 1))


def intrinsics(f_px, W, H):
    return np.array([[f_px, 0.0, W / 2.0], [0.0, f_px, H / 2.0], [0.0, 0.0, 1.0]])


def lens_mm(f_px, W):
    """Blender focal length (mm) of a horizontal-fit 36 mm sensor that gives f_px pixels."""
    return f_px * SENSOR_WIDTH_MM / W


def opencv_extrinsics(c2w):
    """World -> OpenCV camera (4, 4) from a Blender camera matrix_world (4, 4)."""
    return BLENDER_TO_OPENCV @ np.linalg.inv(c2w)


def framing_distance(extent, f_px, W, H, fill=0.7):
    """Distance at which a subject of the given extent spans `fill` of the shorter useful side."""
    return extent * f_px / (fill * min(W, 1.6 * H))
