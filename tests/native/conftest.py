"""Fixtures for the tests of the native module and the CLI."""
import os
import pathlib
import sys

import cv2
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("S3O_BUILD_DIR", ROOT / "build"))
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(BUILD / "python"))


@pytest.fixture(scope="session")
def native():
    try:
        import s3o_native
    except ImportError as e:  # the build is part of the test: a missing module fails
        pytest.fail(f"the native module is not built in {BUILD / 'python'}: {e}")
    return s3o_native


@pytest.fixture(scope="session")
def cli():
    exe = BUILD / "bin" / "s3o"
    if not exe.exists():
        pytest.fail(f"the CLI is not built: {exe}")
    return str(exe)


@pytest.fixture
def davis():
    """A DAVIS sequence folder, or a skip saying why there is none."""
    def get(name):
        d = SHARED / "data" / "davis" / name
        if not d.exists():
            pytest.skip(f"{d} is absent (the shared evaluation data is not on this machine)")
        return d
    return get


def write_clip(folder, frames=5, size=(160, 96), speed=3, mask_ext="png"):
    """A textured disc moving right over a textured background: frames/ and masks/."""
    folder = pathlib.Path(folder)
    (folder / "frames").mkdir(parents=True, exist_ok=True)
    (folder / "masks").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    w, h = size
    bg = cv2.resize(rng.integers(0, 255, (h // 8 + 1, w // 8 + 1, 3), dtype=np.uint8), (w, h),
                    interpolation=cv2.INTER_CUBIC)
    tex = cv2.resize(rng.integers(0, 255, (h // 8 + 1, w // 4 + 1, 3), dtype=np.uint8), (2 * w, h),
                     interpolation=cv2.INTER_CUBIC)
    for t in range(frames):
        mask = np.zeros((h, w), np.uint8)
        cv2.circle(mask, (w // 3 + speed * t, h // 2), h // 4, 255, -1)
        frame = bg.copy()
        moved = tex[:, w // 2 - speed * t: w // 2 - speed * t + w]
        frame[mask > 0] = moved[mask > 0]
        cv2.imwrite(str(folder / "frames" / f"{t:05d}.png"), frame)
        cv2.imwrite(str(folder / "masks" / f"{t:05d}.{mask_ext}"), mask)
    return folder / "frames", folder / "masks"


def box_around(mask, margin=3):
    """The box [x0, y0, x1, y1] (continuous pixels) around a mask's pixels, `margin` wider."""
    ys, xs = np.nonzero(mask)
    return [float(xs.min()) - margin, float(ys.min()) - margin, float(xs.max()) + 1 + margin,
            float(ys.max()) + 1 + margin]


@pytest.fixture
def clip(tmp_path):
    return write_clip(tmp_path / "clip")
