import csv

import numpy as np
import torch

from model.data.dataset import build_dataset, load_split
from model.network.dgcnn import DGCNNPartSeg, class_part_scores
from model.training.data import batches, cached_subsets
from model.training.loss import class_loss_weights, weighted_part_loss
from model.training.train import load_config, train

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


def test_training_command_writes_checkpoints_log_and_resumes(tmp_path):
    build_dataset(tmp_path / "data", seed=0, per_class=7, variants=False)
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(TINY)
    config = load_config(cfg_path)
    run = train(config, tmp_path / "runs", tmp_path / "data", max_steps=2)
    for name in ("best.pt", "last.pt", "log.csv", "curves.png"):
        assert (run / name).exists(), name
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    config["phases"][0]["epochs"] = 3
    train(config, tmp_path / "runs", tmp_path / "data", resume=True, max_steps=1)
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2", "3"]
    state = torch.load(run / "last.pt", weights_only=False)
    assert state["epoch"] == 2 and len(state["loss_weights"]) == 6
