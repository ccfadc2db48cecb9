"""scripts/evaluate agrees with ../shared/tools/pckt.py to 0.5 points of PCK-T on the DAVIS
sequences with keypoints, for a bundle and for the no-motion baseline."""
import json

import pytest

from eval_common import DATA, PCKT, PY, REPO, need, run
from s3o_eval import synthetic

NO_MOTION = {"dog": 12.9, "horsejump-high": 11.3, "breakdance": 7.9}


def both(bundle, data, *flags):
    ours = run([PY, REPO / "scripts" / "evaluate", bundle, data, "--json", *flags])
    ref = run([PY, PCKT, bundle, data, "--json", *flags])
    assert ours.returncode == 0 and ref.returncode == 0, ours.stderr + ref.stderr
    return json.loads(ours.stdout), json.loads(ref.stdout)


@pytest.mark.parametrize("seq", sorted(NO_MOTION))
def test_agrees_with_the_reference_evaluator(seq, tmp_path):
    need(PCKT, "the reference evaluator pckt.py")
    data = DATA / "davis" / seq
    need(data, f"DAVIS {seq}")
    ours, ref = both("-", data, "--zero")
    assert abs(ours["PCK-T"] - ref["PCK-T"]) <= 0.5
    assert round(ours["PCK-T"], 1) == NO_MOTION[seq]
    bundle = synthetic.fan_bundle(str(data), str(tmp_path / "fan"), angles=32, rings=4)
    ours, ref = both(bundle, data)
    assert 5 < ref["PCK-T"] < 95, "the crude bundle should give a nontrivial score"
    assert abs(ours["PCK-T"] - ref["PCK-T"]) <= 0.5
    assert ours["pairs_keypoints"] == ref["pairs_keypoints"]
    # the reference fills silhouettes half a pixel off the bundle's pixel-centre convention
    assert abs(ours["mIoU"] - ref["mIoU"]) < 0.02
