"""scripts/bench: sections, markers, measured children, and a whole run with a stand-in CLI."""
import os
import stat
import sys

import numpy as np
import pytest

import eval_scenes as scenes
from eval_common import LIB, PY, REPO, run
from s3o_bench import cli, document, pipeline
from s3o_bench import clips as clipmod
from s3o_bench.sections import scaling


def test_sections_have_a_name_a_one_line_title_and_run():
    mods = cli.discover()
    names = [m.NAME for m in mods]
    assert {"reconstruction", "rendering", "evaluator"} <= set(names)
    assert len(set(names)) == len(names)
    for m in mods:
        assert m.TITLE and "\n" not in m.TITLE and callable(m.run)


def test_only_the_marked_section_is_rewritten(tmp_path):
    path = str(tmp_path / "B.md")
    document.update(path, {"a": "first A", "b": "first B"}, ["a", "b"])
    text = open(path).read()
    assert text.index("first A") < text.index("first B") and text.startswith("# Benchmarks")
    with open(path, "a") as f:
        f.write("\nA note by hand.\n")
    document.update(path, {"b": "second B"})
    text = open(path).read()
    assert "second B" in text and "first B" not in text and "first A" in text and "A note by hand." in text
    document.update(path, {"c": "new C"})
    assert document.sections_in(path) == ["a", "b", "c"]


def test_children_are_measured(tmp_path):
    m = pipeline.run_measured([sys.executable, "-c", "b = bytearray(80_000_000); print('done')"],
                              str(tmp_path / "log"))
    assert m.returncode == 0 and m.last_line == "done"
    assert m.peak_mb > 75 and m.wall_s > 0
    m = pipeline.run_measured([sys.executable, "-c", "import time; time.sleep(30)"], str(tmp_path / "log"), timeout=0.5)
    assert m.timed_out and m.returncode != 0


def test_a_missing_cli_is_reported_not_run(tmp_path):
    info = pipeline.detect(str(tmp_path / "s3o"))
    assert not info["available"] and "not built" in info["reason"]
    r = pipeline.run_clip(None, str(tmp_path / "s3o"), info, str(tmp_path))
    assert r.status.startswith("not yet available")


FAKE = """\
#!{py}
# a stand-in for build/bin/s3o: 'reconstruct' writes the true plate as the bundle
import json, os, sys
sys.path.insert(0, {lib!r}); sys.path.insert(0, {tests!r})
if sys.argv[1:] == ["--help"]:
    print("Subcommands:\\n  reconstruct   footage in, bundle out\\n  info   describe")
    sys.exit(0)
print(" ".join(sys.argv[1:]))
args = dict(zip(sys.argv[2::2], sys.argv[3::2]))
import numpy as np, eval_scenes as scenes
from s3o_eval.synthetic import write_bundle
V, F = scenes.plate_sequence({offsets})
write_bundle(args["--out"], V, F, scenes.K, extra={{"phases": {{"preprocess_s": 0.5, "fine_s": 1.5}}}})
print("bundle: " + args["--out"])
if sys.argv[1] == "coarse":  # the coarse phase's summary: the frame moves above a working size of 600
    size = int(args.get("--working-size", 480))
    print(json.dumps({{"canonical_frame": 0 if size < 600 else 3, "canonical_reason": f"chosen at {{size}}"}}))
    sys.exit(0)
chosen = int(sys.argv[sys.argv.index("--canonical-frame") + 1]) if "--canonical-frame" in sys.argv else 1
coarse = {{"canonical_frame": chosen, "canonical_candidates": [0, 1, 3], "endpoints": 5 + chosen,
          "symmetric_pairs": 2}}
print(json.dumps({{"epochs_run": 3, "skeleton_settled_after": 2, "stages": [{{"stage": "start"}}], "bones": 7,
                  "coarse": coarse}}, indent=1))
"""


def bench_on_a_plate(tmp_path, section, document=None, name="plate", truth_offsets=None):
    """scripts/bench --only SECTION on the plate clip (in a folder called `name`) with the
    stand-in CLI: (the run, the document's text, the clip's first row of its table as column ->
    cell). With `truth_offsets` the clip is a rendered one: its groundtruth/ holds the plate
    at those offsets, while the stand-in's bundle keeps the moving plate."""
    offsets = [0, 4, 8, 12]
    data = tmp_path / name
    scenes.plate_data(data, offsets)
    if truth_offsets is not None:
        V, F = scenes.plate_sequence(truth_offsets)
        (data / "groundtruth").mkdir()
        np.save(data / "groundtruth" / "posed_vertices.npy", V)
        np.save(data / "groundtruth" / "faces.npy", F)
        np.save(data / "groundtruth" / "intrinsics.npy", np.repeat(scenes.K[None], len(V), axis=0))
    fake = tmp_path / "s3o"
    fake.write_text(FAKE.format(py=PY, lib=str(LIB), tests=os.path.dirname(__file__), offsets=offsets))
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    out = tmp_path / "BENCH.md"
    if document is not None:
        out.write_text(document)
    r = run([PY, REPO / "scripts" / "bench", "--only", section, "--clips", data, "--s3o", fake,
             "--out", out, "--cache", tmp_path / "cache"])
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text()
    row = next(l for l in text.splitlines() if l.startswith(f"| {name} |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    header = next(l for l in text.splitlines() if l.startswith("| clip |"))
    return r, text, dict(zip([c.strip() for c in header.strip("|").split("|")], cells))


def test_a_whole_run_writes_the_table(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "reconstruction", "# Benchmarks\n\nkept text\n")
    assert "kept text" in text and "<!-- bench:reconstruction -->" in text and "<!-- /bench:reconstruction -->" in text
    assert "scripts/bench --only reconstruction" in text
    assert col["status"] == "ok" and col["frames"] == "4"
    assert col["PCK-T"] == "100.0" and col["mIoU"] == "1.000" and col["preprocess s"] == "0.5"
    assert col["fine s"] == "1.5" and float(col["peak MB"]) > 0
    assert col["epochs (settled)"] == "3 (M-step 2)"  # from the summary the CLI printed last
    assert col["F@2%"] == col["F@2% each frame"] == "—"  # the plate has no true mesh
    assert col["CD-J2J"] == col["CD-J2J each frame"] == "—"  # nor a true skeleton
    r = run([PY, REPO / "scripts" / "bench", "--only", "nosuch", "--out", tmp_path / "BENCH.md"])
    assert r.returncode == 2 and "nosuch" in r.stderr


def test_the_table_tells_the_two_alignments_of_a_rendered_clip_apart(tmp_path):
    # The truth travels ten times as far as the bundle: each frame aligned on its own, the
    # shapes agree exactly; one similarity for the whole clip cannot undo the travel.
    _, _, col = bench_on_a_plate(tmp_path, "reconstruction", truth_offsets=[0, 40, 80, 120])
    assert col["F@2% each frame"] == "100.0"
    assert float(col["F@2%"]) < 50, col


@pytest.mark.parametrize("section,setting", [("rest-prior", "--rest-prior 4"), ("no-texture", "--texture 0"),
                                             ("no-limb-plane", "--limb-plane 0"),
                                             ("midline-plane", "--midline-plane 15"),
                                             ("laplacian", "--laplacian 1")])
def test_a_variant_section_runs_every_clip_with_its_setting(tmp_path, section, setting):
    _, text, col = bench_on_a_plate(tmp_path, section)
    assert f"<!-- bench:{section} -->" in text and setting in text
    assert col["status"] == "ok" and col["PCK-T"] == "100.0" and col["mIoU"] == "1.000"
    logs = list((tmp_path / "cache" / "runs").glob(f"{section}-*/reconstruct.log"))
    assert len(logs) == 1 and setting in logs[0].read_text()


def test_extra_arguments_reach_every_step(tmp_path):
    fake = tmp_path / "s3o"
    fake.write_text(f"#!{PY}\nimport sys\nprint(' '.join(sys.argv[1:]))\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    clip = clipmod.Clip("c", "folder", str(tmp_path))
    info = {"available": True, "reason": "", "subcommands": ["reconstruct"]}
    r = pipeline.run_clip(clip, str(fake), info, str(tmp_path / "work"), extra=["--merge-threshold", "0.9"])
    assert r.status.startswith("no bundle")     # the stand-in writes none
    assert r.summary == {}                      # nor a closing summary
    (tmp_path / "half.log").write_text("progress 50%\n{\n \"epochs_run\": 2,\n")  # cut short
    assert pipeline.closing_summary(str(tmp_path / "half.log")) == {}
    assert pipeline.closing_summary(str(tmp_path / "absent.log")) == {}
    log = (tmp_path / "work" / "reconstruct.log").read_text()
    assert log.startswith("reconstruct --footage") and log.rstrip().endswith("--merge-threshold 0.9")


def test_scaling_links_the_first_frames(tmp_path):
    src = tmp_path / "clip"
    for sub in ("frames", "masks"):
        (src / sub).mkdir(parents=True)
        for i in range(5):
            (src / sub / f"{i:05d}.png").write_text(f"{sub} {i}")
    part = scaling.first_frames(clipmod.Clip("clip", "rendered", str(src)), 3, str(tmp_path / "part"))
    assert part.frames == 3 and part.footage == str(tmp_path / "part" / "frames")
    assert sorted(os.listdir(part.masks)) == ["00000.png", "00001.png", "00002.png"]
    assert (tmp_path / "part" / "frames" / "00002.png").read_text() == "frames 2"
    with pytest.raises(RuntimeError, match="fewer than 9"):
        scaling.first_frames(clipmod.Clip("clip", "rendered", str(src)), 9, str(tmp_path / "part"))


def test_granularity_runs_each_threshold_and_says_whether_the_count_falls(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "granularity")
    assert "<!-- bench:granularity -->" in text
    logs = sorted(p.read_text() for p in (tmp_path / "cache" / "runs").glob("granularity-plate-*/reconstruct.log"))
    assert len(logs) == 4
    for setting in ("--merge-threshold 0.99", "--merge-threshold 0.95", "--merge-threshold 0.90",
                    "--no-skeleton-update"):
        assert sum(setting in log for log in logs) == 1, setting
    # the stand-in writes the same bundle, without bones, whatever t_o: the count does not fall
    verdict = next(l for l in text.splitlines() if l.startswith("| plate |") and "/" in l.split("|")[2])
    assert [c.strip() for c in verdict.strip("|").split("|")][1:] == ["0 / 0 / 0", "no"]


def test_granularity_falls_only_when_every_step_drops():
    from s3o_bench.sections import granularity
    assert granularity.falls([18, 15, 7]) == "yes"
    assert granularity.falls([18, 18, 15]) == "no"
    assert granularity.falls([18, None, 15]) == "—"


def test_stability_runs_each_mesh_size_and_gives_mean_and_spread(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "stability")
    assert "<!-- bench:stability -->" in text
    logs = sorted(p.read_text() for p in (tmp_path / "cache" / "runs").glob("stability-plate-*/reconstruct.log"))
    assert len(logs) == 3
    for size in ("1800", "2000", "2200"):
        assert sum(f"--mesh-vertices {size}" in log for log in logs) == 1, size
    assert col["masks"] == "given masks" and col["status"] == "ok"
    assert col["PCK-T at 1800 / 2000 / 2200 vertices"] == "100.0 / 100.0 / 100.0"
    assert col["PCK-T mean ± sd"] == "100.0 ± 0.0" and col["mIoU mean ± sd"] == "1.000 ± 0.000"
    assert col["CD-J2J mean ± sd"] == "—"       # no true skeleton
    assert "gap of issue 8" not in text          # only the end-to-end clips run from the box


def test_stability_runs_the_end_to_end_clips_from_the_box_too(tmp_path):
    _, text, _ = bench_on_a_plate(tmp_path, "stability", name="dog")
    box_logs = list((tmp_path / "cache" / "runs").glob("stability-dog-box-*/reconstruct.log"))
    assert len(box_logs) == 3 and all("--box " in p.read_text() for p in box_logs)
    assert all("--masks" not in p.read_text() for p in box_logs)
    ours = next(l for l in text.splitlines() if l.startswith("| dog | our masks (box) |"))
    assert "100.0 / 100.0 / 100.0" in ours
    gap = next(l for l in text.splitlines() if l.startswith("| dog |") and "0.0 / 0.0 / 0.0" in l)
    assert gap.rstrip().endswith("| 0.0 ± 0.0 |")


def test_stability_spread_is_the_mean_and_sample_deviation_of_what_is_there():
    from s3o_bench.sections import stability
    assert stability.spread([1.0, 2.0, 3.0], 1) == "2.0 ± 1.0"
    assert stability.spread([None, 4.0], 2) == "4.00 ± 0.00"
    assert stability.spread([None, None], 1) == "—"


def test_canonical_lifts_every_side_view_candidate_from_both_masks(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "canonical", name="dog")
    assert "<!-- bench:canonical -->" in text
    runs = tmp_path / "cache" / "runs"
    for tag in ("", "box-"):
        auto = (runs / f"canonical-dog-{tag}auto" / "reconstruct.log").read_text()
        assert "--canonical-frame" not in auto
        for f in (0, 3):  # the candidates other than the automatic choice (1)
            assert f"--canonical-frame {f}" in (runs / f"canonical-dog-{tag}{f}" / "reconstruct.log").read_text()
        assert not (runs / f"canonical-dog-{tag}1").exists()
    assert all("--box " in p.read_text() for p in runs.glob("canonical-dog-box-*/reconstruct.log"))
    rows = [[c.strip() for c in l.strip("|").split("|")] for l in text.splitlines() if l.startswith("| dog |")]
    table = [r for r in rows if len(r) == 10]
    assert [(r[1], r[2], r[3]) for r in table] == [
        ("given masks", "1", "automatic"), ("given masks", "0", "--canonical-frame 0"),
        ("given masks", "3", "--canonical-frame 3"), ("our masks (box)", "1", "automatic"),
        ("our masks (box)", "0", "--canonical-frame 0"), ("our masks (box)", "3", "--canonical-frame 3")]
    assert [r[5] for r in table[:3]] == ["6", "5", "8"]  # the lifted frame's endpoints, from its own run
    assert all(r[4] == "ok" and r[6] == "2" and r[7] == "7" and r[8] == "100.0" for r in table)
    summary = [r for r in rows if len(r) == 5]
    assert summary == [["dog", "given masks", "0, 1, 3", "100.0", "100.0 – 100.0"],
                       ["dog", "our masks (box)", "0, 1, 3", "100.0", "100.0 – 100.0"]]


def test_canonical_sizes_runs_the_coarse_phase_at_each_working_size(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "canonical-sizes")
    assert "<!-- bench:canonical-sizes -->" in text
    runs = tmp_path / "cache" / "runs"
    for size in (400, 480, 560, 640, 720):
        log = (runs / f"plate-canonical-{size}" / "coarse.log").read_text()
        assert log.startswith("coarse ") and f"--working-size {size} " in log
    assert [col[f"frame at {s}"] for s in (400, 480, 560, 640, 720)] == ["0", "0", "0", "3", "3"]
    assert col["frames apart"] == "3" and col["status"] == "ok"
    # the default size's reason is given, and the others' only where their frame lies farther off
    assert "- plate at 480: chosen at 480" in text and "- plate at 640: chosen at 640" in text
    assert "- plate at 400:" not in text and "- plate at 560:" not in text
    from s3o_bench.sections import canonical_sizes
    assert canonical_sizes.spread([3, 3, 3]) == "0"
    assert canonical_sizes.spread([31, 29, 34]) == "5"
    assert canonical_sizes.spread([3, None, 3]) == "—"


def test_canonical_runs_a_clip_without_a_box_from_its_given_masks_only(tmp_path):
    _, text, col = bench_on_a_plate(tmp_path, "canonical")
    assert col["masks"] == "given masks" and col["chosen by"] == "automatic"
    assert not list((tmp_path / "cache" / "runs").glob("canonical-plate-box-*"))
    from s3o_bench.sections import canonical
    assert canonical.pckt_range([78.6, None, 61.24, 70.0]) == "61.2 – 78.6"
    assert canonical.pckt_range([None]) == "—"
