"""scripts/evaluate as a command: JSON, pictures, and exit code 2 with a sentence naming the
file on bad input."""
import json
import os

import numpy as np
import pytest

import eval_scenes as scenes
from eval_common import PY, REPO, run
from s3o_eval.synthetic import write_bundle

EVALUATE = REPO / "scripts" / "evaluate"


@pytest.fixture
def case(tmp_path):
    data = tmp_path / "plate"
    V, F = scenes.plate_data(data, [0, 5, 10])
    bundle = tmp_path / "bundle"
    write_bundle(bundle, V, F, scenes.K)
    return bundle, data, V, F


def evaluate(*args):
    return run([PY, EVALUATE, *args])


def test_json_output_has_the_reference_keys(case, tmp_path):
    bundle, data, _, _ = case
    r = evaluate(bundle, data, "--json", "--pictures", tmp_path / "pics")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["PCK-T"] == 100.0 and out["mIoU"] == 1.0
    assert os.path.exists(tmp_path / "pics" / "overview.jpg") and len(out["pictures"]) >= 2
    r = evaluate("-", data, "--zero", "--json")
    assert r.returncode == 0 and "PCK-T" in json.loads(r.stdout) and "mIoU" in json.loads(r.stdout)
    assert set(out["PCK-T_by_distance"]) == {"1-5"}  # the plate's frames 0, 1 and 2
    r = evaluate(bundle, data)
    assert r.returncode == 0 and "PCK-T" in r.stdout
    assert "frames apart 1-5 100 %" in r.stdout


def bad(args, *names):
    r = evaluate(*args)
    assert r.returncode == 2, r.stdout + r.stderr
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and line.startswith("evaluate: ") and line.endswith(".")
    for n in names:
        assert str(n) in line, line
    return line


def test_bad_inputs_exit_2_naming_the_file(case, tmp_path):
    bundle, data, V, F = case
    bad([bundle, tmp_path / "nowhere"], "nowhere")
    bad([tmp_path / "nobundle", data], "nobundle")
    os.remove(bundle / "intrinsics.npy")
    bad([bundle, data], "intrinsics.npy")
    np.save(bundle / "intrinsics.npy", np.zeros((2, 3, 3), np.float32))
    bad([bundle, data], "intrinsics.npy")
    write_bundle(bundle, V[:2], F, scenes.K)
    bad([bundle, data], "posed_vertices.npy", "masks")
    write_bundle(bundle, V, F + 100, scenes.K)
    bad([bundle, data], "faces.npy")
    (bundle / "posed_vertices.npy").write_bytes(b"not numpy")
    bad([bundle, data], "posed_vertices.npy")
    write_bundle(bundle, V, F, scenes.K)
    (data / "keypoints.json").write_text('{"annotations": [{"frame": 0}]}')
    bad([bundle, data], "keypoints.json")
    (data / "keypoints.json").write_text("{not json")
    bad([bundle, data], "keypoints.json")
    os.remove(data / "keypoints.json")
    (data / "masks" / "00001.png").write_bytes(b"broken")
    bad([bundle, data], "00001.png")
    bad([bundle], "usage")
