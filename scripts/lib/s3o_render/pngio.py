"""A minimal PNG writer (zlib), so that masks can be written from Blender's Python with numpy
alone."""
import struct
import zlib

import numpy as np


def _chunk(kind, data):
    c = struct.pack(">I", len(data)) + kind + data
    return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def write_png(path, img):
    """img (H, W) uint8 greyscale or (H, W, 3) uint8 RGB."""
    img = np.ascontiguousarray(img, np.uint8)
    H, W = img.shape[:2]
    colour = 0 if img.ndim == 2 else 2
    raw = np.concatenate([np.zeros((H, 1), np.uint8), img.reshape(H, -1)], 1).tobytes()
    png = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, colour, 0, 0, 0))
    png += _chunk(b"IDAT", zlib.compress(raw, 6)) + _chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)
