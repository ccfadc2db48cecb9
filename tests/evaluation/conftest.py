"""Set-up of the evaluation tests: scripts/lib on the path, and one small creature rendered by
Blender for the whole session."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_common import PY, REPO, need_blender, run  # noqa: E402


@pytest.fixture(scope="session")
def creature_clip(tmp_path_factory):
    """4 frames of creature seed 3 at 192x108 on a plain, transparent background."""
    need_blender()
    out = tmp_path_factory.mktemp("render") / "creature"
    r = run([PY, REPO / "scripts" / "render_groundtruth", "--subject", "creature", "--seed", "3",
             "--frames", "4", "--sweep", "40", "--size", "192x108", "--background", "plain", "--alpha",
             "--keypoint-every", "1", "--out", out, "--blend", out.parent / "creature.blend"])
    assert r.returncode == 0, r.stdout + r.stderr
    return out
