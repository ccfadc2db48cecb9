"""Where scripts/evaluate and ../shared/tools/pckt.py differ, and why (mIoU).

pckt.py draws a bundle's silhouette with one cv2.fillPoly call over all projected triangles.
fillPoly fills by the even-odd rule over all edges, so where the front and the back of a
closed mesh overlap (every pixel of a watertight surface) coverage cancels and the
silhouette comes out as a lace of triangle edges. Its own z-buffer `raster` (used for PCK-T)
covers those pixels. Our evaluator follows the z-buffer: its mIoU equals the IoU of
pckt.raster's coverage, and the PCK-T of both tools is the same.
"""
import importlib.util
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PCKT = ROOT.parent / "shared" / "tools" / "pckt.py"


@pytest.fixture(scope="module")
def pckt():
    if not PCKT.exists():
        pytest.skip(f"{PCKT} is absent on this machine")
    spec = importlib.util.spec_from_file_location("pckt", PCKT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def closed_box(center=(0.0, 0.0, 5.0), half=1.0):
    """A watertight cube, counter-clockwise from outside."""
    c = np.array(center)
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half + c
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.int64)
    return V, F


def test_reference_fillpoly_silhouette_loses_a_closed_mesh(pckt):
    import sys
    sys.path.insert(0, str(ROOT / "scripts" / "lib"))
    from s3o_eval import raster
    V, F = closed_box()
    K = np.array([[200.0, 0, 160], [0, 200.0, 120], [0, 0, 1]])
    fid, _ = pckt.raster(V, F, K, 320, 240)
    zbuffer = fid >= 0
    # The cube's front face spans x, y in [-1, 1] at z = 4: 100 x 100 pixels around the centre.
    assert abs(int(zbuffer.sum()) - 100 * 100) < 300
    ours = raster.silhouette(V, F, K, 320, 240)
    assert (ours == zbuffer).mean() > 0.999
    reference = pckt.silhouette(V, F, K, 320, 240)
    # even-odd over front and back faces: far less than the true coverage
    assert reference.sum() < 0.6 * zbuffer.sum()
