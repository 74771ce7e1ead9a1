"""graspseg-segment: file lists, shards that cover the list once, and answers equal to the service's path."""

import json
from pathlib import Path

import numpy as np
import pytest

from model.classes import resolve_class
from model.inference import Segmenter
from model.pipeline import segment_upload
from model.segment_files import Job, JobListError, main, read_jobs, shard

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_list_gives_each_line_its_class_and_the_default_to_the_rest(tmp_path):
    listing = tmp_path / "files.txt"
    listing.write_text("# scans\na.ply mug\n\nb.npy\nc.pcd 3\n")
    jobs = read_jobs([Path("z.ply")], listing, default_class="bottle")
    assert jobs == [Job(Path("z.ply"), "bottle"), Job(Path("a.ply"), "mug"), Job(Path("b.npy"), "bottle"), Job(Path("c.pcd"), "knife")]


@pytest.mark.parametrize(
    ("text", "default", "message"),
    [
        ("a.ply\n", None, "files.txt:1: no class for a.ply"),
        ("a.ply cup\n", None, "files.txt:1:"),
        ("a b c\n", "mug", r"expected 'PATH \[CLASS\]'"),
    ],
)
def test_a_bad_list_line_is_named_with_how_to_fix_it(tmp_path, text, default, message):
    listing = tmp_path / "files.txt"
    listing.write_text(text)
    with pytest.raises(JobListError, match=message):
        read_jobs([], listing, default)


def test_shards_are_disjoint_and_cover_every_file_once():
    jobs = [Job(Path(f"{i}.ply"), "mug") for i in range(23)]
    shards = [shard(jobs, i, 4) for i in range(4)]
    assert sorted(j.path.name for s in shards for j in s) == sorted(j.path.name for j in jobs)
    assert max(map(len, shards)) - min(map(len, shards)) <= 1
    with pytest.raises(JobListError, match="not in 0..3"):
        shard(jobs, 4, 4)


def test_two_shards_label_every_file_as_the_service_path_does_and_report_the_bad_one(tmp_path, random_weights):
    bad = tmp_path / "bad.npy"
    bad.write_bytes(b"\x93NUMPY not really")
    listing = tmp_path / "files.txt"
    listing.write_text(f"{EXAMPLES / 'mug.ply'} mug\n{EXAMPLES / 'knife.npy'} knife\n{bad} mug\n")
    out = tmp_path / "out"
    codes = [
        main(["--list", str(listing), "--out", str(out), "--weights", str(random_weights), "--shard-index", str(i), "--shard-count", "2"])
        for i in (0, 1)
    ]
    assert codes == [1, 0]  # shard 0 holds the mug and the bad file, shard 1 the knife
    summaries = [json.loads((out / f"summary_{i:04d}.json").read_text()) for i in (0, 1)]
    assert [s["labelled"] for s in summaries] == [1, 1] and list(summaries[0]["failed"]) == [str(bad)]
    segmenter = Segmenter.from_file(random_weights)
    for name, cls in (("000000_mug.json", "mug"), ("000001_knife.json", "knife")):
        answer = json.loads((out / name).read_text())
        source = EXAMPLES / Path(answer["file"]).name
        expected = segment_upload(segmenter, resolve_class(cls), source.read_bytes(), source.name).segmentation.labels
        assert answer["num_points"] == len(expected) and np.array_equal(answer["labels"], expected)
        assert answer["model"]["sha256"] == segmenter.card.sha256
        assert sum(r["point_count"] for r in answer["grasp_regions"]) <= sum(answer["labels"])


def test_a_folder_with_workers_then_a_resume_that_skips_what_is_done(tmp_path, random_weights):
    scans = tmp_path / "scans"
    (scans / "deeper").mkdir(parents=True)
    (scans / "a_mug.ply").write_bytes((EXAMPLES / "mug.ply").read_bytes())
    (scans / "deeper" / "b_knife.npy").write_bytes((EXAMPLES / "knife.npy").read_bytes())
    (scans / "notes.md").write_text("not a cloud")
    out = tmp_path / "out"
    common = [str(scans), "--class", "mug", "--out", str(out), "--weights", str(random_weights)]
    assert main([*common, "--workers", "2"]) == 0
    lines = [json.loads(line) for line in (out / "summary_0000.jsonl").read_text().splitlines()]
    assert sorted(line["file"] for line in lines) == [str(scans / "a_mug.ply"), str(scans / "deeper" / "b_knife.npy")]
    assert all(line["status"] == "labelled" and 0 <= line["graspable_fraction"] <= 1 for line in lines)
    single = segment_upload(Segmenter.from_file(random_weights), resolve_class("mug"), (EXAMPLES / "mug.ply").read_bytes(), "mug.ply")
    assert json.loads((out / "000000_a_mug.json").read_text())["labels"] == single.segmentation.labels.tolist()
    (out / "000001_b_knife.json").unlink()  # as if the run had stopped before this file
    assert main([*common, "--resume"]) == 0
    summary = json.loads((out / "summary_0000.json").read_text())
    assert summary["skipped"] == 1 and summary["labelled"] == 1 and (out / "000001_b_knife.json").exists()
