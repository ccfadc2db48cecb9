"""Textures that optical flow can track, and the UVs that pin them to the surface (numpy only).

Images are periodic (filtered white noise in the Fourier domain), so they tile without seams;
UVs come from a box projection of the rest-pose vertices, so the pattern moves with the skin.
"""
import colorsys

import numpy as np


def periodic_noise(size, rng, low, high):
    """(size, size) zero-mean unit-variance noise with spatial frequencies in [low, high]
    cycles per image: a smooth, seamlessly tiling field."""
    white = rng.standard_normal((size, size))
    f = np.fft.fftfreq(size) * size
    r = np.hypot(f[:, None], f[None, :])
    band = np.exp(-0.5 * ((np.log(np.maximum(r, 1e-6)) - np.log(np.sqrt(low * high))) / (0.5 * np.log(high / low) + 1e-6)) ** 2)
    band[0, 0] = 0
    out = np.real(np.fft.ifft2(np.fft.fft2(white) * band))
    return (out - out.mean()) / (out.std() + 1e-12)


def _hsv(h, s, v):
    return np.array(colorsys.hsv_to_rgb(h % 1.0, s, v))


def coat(seed, hue, size=512):
    """RGB float (size, size, 3) in [0, 1]: a coat of blotches (like a giraffe's or a cow's)
    over fine mottling, both of which give flow something to hold on to."""
    rng = np.random.default_rng(10_000 + seed)
    blot = periodic_noise(size, rng, 3, 6) > 0.35
    mid = periodic_noise(size, rng, 12, 28)
    fine = periodic_noise(size, rng, 40, 90)
    sat, val = rng.uniform(0.35, 0.7), rng.uniform(0.6, 0.9)
    base, dark = _hsv(hue, sat, val), _hsv(hue + 0.03, min(1.0, sat + 0.1), 0.4 * val)
    shade = np.clip(0.85 + 0.12 * mid + 0.08 * fine, 0.4, 1.2)[..., None]
    img = np.where(blot[..., None], dark, base) * shade
    return np.clip(img, 0, 1)


def ground(seed, size=512):
    """RGB float (size, size, 3): grass and soil, large patches and small stones."""
    rng = np.random.default_rng(20_000 + seed)
    patches = periodic_noise(size, rng, 2, 5)
    mid = periodic_noise(size, rng, 10, 30)
    fine = periodic_noise(size, rng, 50, 120)
    grass, soil = np.array([0.32, 0.45, 0.18]), np.array([0.55, 0.45, 0.32])
    a = np.clip(0.5 + 0.6 * patches, 0, 1)[..., None]
    img = grass * a + soil * (1 - a)
    img = img * np.clip(0.9 + 0.15 * mid + 0.12 * fine, 0.4, 1.3)[..., None]
    return np.clip(img, 0, 1)


def box_uv(V, F, tile):
    """Per-corner UVs (F, 3, 2) by box projection: each triangle is projected along the axis
    its normal leans on most, coordinates divided by `tile` (metres per texture repeat).
    V (N, 3) rest vertices, F (F, 3)."""
    V = np.asarray(V, float)
    tri = V[F]
    n = np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    axis = n.argmax(1)
    keep = np.array([[1, 2], [0, 2], [0, 1]])[axis]       # the two other axes
    uv = np.take_along_axis(tri, keep[:, None, :].repeat(3, 1), 2)
    # offset each projection so the three do not show the same patch of texture
    uv = uv / tile + 0.37 * axis[:, None, None]
    return uv


def to_blender_pixels(img):
    """Flat RGBA float32 for bpy Image.pixels (rows bottom-up)."""
    h, w, _ = img.shape
    rgba = np.concatenate([img, np.ones((h, w, 1))], 2)[::-1]
    return rgba.astype(np.float32).ravel()
