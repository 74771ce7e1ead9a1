import csv

import numpy as np
import pytest
import torch

from model.data.cache import cached_resampled, cached_subsets
from model.data.dataset import build_dataset, load_split
from model.network.dgcnn import DGCNNPartSeg, class_part_scores
from model.training.config import load_config
from model.training.data import batches, epoch_order
from model.training.loss import class_loss_weights, weighted_part_loss
from model.training.train import append_log, main, train

TINY = """
name = "tiny"
seed = 0
dataset_seed = 0
k = 20
neighbourhood = "mesh"
weighted_loss = true
optimizer = "adam"
lr = 0.001
min_lr = 0.0001
weight_decay = 0.0
schedule = "cosine"
dropout = 0.5
threads = 2
[[phases]]
points = 128
subsets = 1
epochs = 2
batch = 4
[augmentation]
rotation = "so3"
jitter = 0.01
"""


def test_a_few_steps_lower_the_loss(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "train.npz")
    cache = cached_subsets(split, "train", 256, 1, 20, "mesh", tmp_path / "cache")
    weights = torch.tensor(class_loss_weights(split.labels, split.class_ids), dtype=torch.float32)
    torch.manual_seed(0)
    model = DGCNNPartSeg(dropout=0.0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    rng = np.random.default_rng(0)
    pts, cls, nbr, lab = next(batches(split, cache, 8, rng, None))
    losses = []
    for _ in range(12):
        loss = weighted_part_loss(class_part_scores(model(pts, cls, nbr), cls), lab, cls, weights)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert np.mean(losses[-3:]) < 0.7 * np.mean(losses[:3])


@pytest.fixture
def first(tmp_path):
    """The first batch's points of a tiny data set under an augmentation, the same draws each call."""
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "train.npz")
    cache = cached_subsets(split, "train", 64, 1, 20, "mesh", tmp_path / "cache")
    return lambda augmentation: next(batches(split, cache, 4, np.random.default_rng(5), augmentation, shuffle=False))[0]


PLAIN = {"rotation": "up", "jitter": 0.0}


def test_frame_yaw_is_drawn_only_when_the_config_asks(first):
    assert torch.equal(first(PLAIN), first({**PLAIN, "frame_yaw_deg": 0.0}))
    turned = first({**PLAIN, "frame_yaw_deg": 30.0})
    assert not torch.allclose(turned, first(PLAIN))
    # the first cloud's augmentation drew the same numbers; the yaw after its frame keeps its
    # heights and its distances from the up axis
    assert torch.allclose(turned[0, 2], first(PLAIN)[0, 2], atol=1e-6)
    assert torch.allclose(turned[0, :2].norm(dim=0), first(PLAIN)[0, :2].norm(dim=0), atol=1e-5)


def test_frame_flip_is_applied_after_the_canonical_frame(first):
    assert torch.equal(first(PLAIN), first({**PLAIN, "frame_flip": 0.0}))
    # the first cloud (whose augmentation drew the same numbers) reversed along the network
    # frame's x: the canonical frame signs x by the third moment, so a flip before the frame
    # would have been undone
    reversed_, kept = first({**PLAIN, "frame_flip": 1.0})[0], first(PLAIN)[0]
    assert torch.equal(reversed_[0], -kept[0])
    assert torch.equal(reversed_[1:], kept[1:])


def test_training_command_writes_checkpoints_log_and_resumes(tmp_path, capsys):
    build_dataset(tmp_path / "data", seed=0, per_class=7, variants=False)
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(TINY)
    config = load_config(cfg_path)
    config["class_repeat"] = {"eyeglasses": 2}
    run = train(config, tmp_path / "runs", tmp_path / "data", max_steps=2)
    for name in ("best.pt", "last.pt", "log.csv", "curves.png"):
        assert (run / name).exists(), name
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    split = load_split(tmp_path / "data" / "train.npz")
    assert {r["visits"] for r in rows} == {str(len(split) + int((split.class_ids == 1).sum()))}
    config["phases"][0]["epochs"] = 3
    train(config, tmp_path / "runs", tmp_path / "data", resume=True, max_steps=1)
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2", "3"]
    state = torch.load(run / "last.pt", weights_only=False)
    assert state["epoch"] == 2 and len(state["loss_weights"]) == 6
    snapshots = sorted(p.name for p in (run / "epochs").iterdir())
    assert snapshots == ["epoch_01.pt", "epoch_02.pt", "epoch_03.pt"]
    last = torch.load(run / "epochs" / "epoch_03.pt", weights_only=False)
    assert "optimizer" not in last and last["epoch"] == 2
    assert all(torch.equal(last["model"][key], value) for key, value in state["model"].items())
    # --score judges other weights by the run's own validation: the kept epoch scores what it logged
    main([str(cfg_path), "--data", str(tmp_path / "data"), "--score", str(run / "epochs" / "epoch_03.pt")])
    logged = rows[-1]["val_gmiou"]
    assert f"validation gmIoU {logged} (" in capsys.readouterr().out


def test_resampled_clouds_join_the_training_mix(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "train.npz")
    cache = cached_subsets(split, "train", 2048, 1, 20, "mesh", tmp_path / "cache")
    kinds = ["resample", "partial_view"]
    extra = cached_resampled(split, "train", kinds, 20, "mesh", tmp_path / "cache")
    assert extra.points.shape == (len(split), 2, 2048, 3) and extra.neighbours.shape == (len(split), 2, 2048, 20)
    again = cached_resampled(split, "train", kinds, 20, "mesh", tmp_path / "cache")
    assert np.array_equal(again.points, extra.points)
    # each resampled cloud is a new draw of the same surface with its own labels
    assert not np.array_equal(extra.points[0, 0], split.points[0])
    assert 0 < extra.labels[0, 0].mean() < 1
    # points are reframed on the way out, labels are not: they tell which cloud a sample came from
    stored = {y.astype(np.int64).tobytes() for y in split.labels}
    fresh = {y.astype(np.int64).tobytes() for y in extra.labels.reshape(-1, 2048)} - stored
    seen_stored = seen_fresh = False
    rng = np.random.default_rng(0)
    for pts, _cls, nbr, lab in batches(split, cache, 8, rng, None, resampled=extra):
        assert pts.shape[1:] == (3, 2048) and nbr.shape[1:] == (2048, 20) and lab.shape[1:] == (2048,)
        assert int(nbr.max()) < 2048
        seen_stored |= any(y.numpy().tobytes() in stored for y in lab)
        seen_fresh |= any(y.numpy().tobytes() in fresh for y in lab)
    assert seen_stored and seen_fresh


def test_a_fine_tune_starts_from_init_from_with_a_fresh_log(tmp_path):
    build_dataset(tmp_path / "data", seed=0, per_class=7, variants=False)
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(TINY)
    base = train(load_config(cfg_path), tmp_path / "runs", tmp_path / "data", max_steps=1)
    tuned = load_config(cfg_path)
    tuned.update(name="tiny_tuned", init_from=str(base / "last.pt"))
    tuned["phases"][0]["epochs"] = 1
    run = train(tuned, tmp_path / "runs", tmp_path / "data", max_steps=0)  # no step: weights must be the base's
    start, after = torch.load(base / "last.pt", weights_only=False)["model"], torch.load(run / "last.pt", weights_only=False)["model"]
    assert start.keys() == after.keys() and all(torch.equal(start[key], after[key]) for key in start)
    assert [r["epoch"] for r in csv.DictReader(open(run / "log.csv"))] == ["1"]


def test_class_repeat_visits_a_hard_class_more_often_each_epoch(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "train.npz")
    rng = np.random.default_rng(0)
    plain = epoch_order(split, rng)
    assert sorted(plain.tolist()) == list(range(len(split)))
    order = epoch_order(split, rng, {"eyeglasses": 3})
    visits = np.bincount(order, minlength=len(split))
    eyeglasses = split.class_ids == 1
    assert eyeglasses.any() and (visits[eyeglasses] == 3).all() and (visits[~eyeglasses] == 1).all()
    cache = cached_subsets(split, "train", 128, 1, 20, "mesh", tmp_path / "cache")
    seen = sum(len(cls) for _pts, cls, _nbr, _lab in batches(split, cache, 8, rng, None, order=order))
    assert seen == len(order)
    with pytest.raises(ValueError, match="at least 1"):
        epoch_order(split, rng, {"mug": 0})


def test_a_log_written_with_fewer_columns_is_rewritten_under_the_new_header(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("epoch,lr\n1,0.1\n")
    append_log(log, ["epoch", "visits", "lr"], {"epoch": 2, "visits": 9, "lr": 0.05})
    append_log(log, ["epoch", "visits", "lr"], {"epoch": 3, "visits": 9, "lr": 0.01})
    rows = list(csv.DictReader(open(log)))
    assert rows == [
        {"epoch": "1", "visits": "", "lr": "0.1"},
        {"epoch": "2", "visits": "9", "lr": "0.05"},
        {"epoch": "3", "visits": "9", "lr": "0.01"},
    ]
