"""The report pipeline end to end on a tiny data set with tiny random-weight models."""

import numpy as np
import pytest
import torch

from model.data.dataset import build_dataset
from model.data.realdata import FILES
from model.evaluation.report import load_methods, run_report, shipped_epochs
from model.export import export
from model.network.pointnet import PointNetPartSeg
from model.network.pointnet2 import PointNet2PartSeg


def _fake_realdata(root):
    """Two blocky 'objects' per real class in the real files' layout (the real data stays outside)."""
    folder = root / "grasp-voxels"
    folder.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for name, file in FILES.items():
        grids = np.zeros((2, 32, 32, 32), np.uint8)
        grids[:, 8:24, 8:24, 4:28] = 1
        grasp = grids.copy()
        grasp[:, :, :, 4:12] = 0
        grids[1] *= rng.random((32, 32, 32)) > 0.3
        np.savez(folder / file, **{f"{name}_point_cloud_models": grids, f"{name}_point_cloud_grasp_affordance": grasp & grids})


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    build_dataset(root / "data", seed=0, per_class=7, variants=True)
    torch.manual_seed(0)
    export(
        PointNetPartSeg(global_channels=32).eval(),
        root / "pn.pt",
        {"architecture": "pointnet", "neighbourhood": {"method": "knn"}},
        points=128,
    )
    export(
        PointNet2PartSeg(npoints=(16, 4), nsamples=(8, 8)).eval(),
        root / "pn2.pt",
        {"architecture": "pointnet2", "neighbourhood": {"method": "knn"}},
        points=128,
    )
    return root


def _config(root, dgcnn):
    path = root / "report.toml"
    path.write_text(
        'control = "ours"\n'
        f'[[methods]]\nkey = "pn"\nlabel = "PointNet"\nweights = "{root / "pn.pt"}"\npaper_gmiou = 87.22\n'
        f'[[methods]]\nkey = "pn2"\nlabel = "PointNet++"\nweights = "{root / "pn2.pt"}"\n'
        f'[[methods]]\nkey = "ours"\nlabel = "Enhanced DGCNN"\nweights = "{dgcnn}"\n'
    )
    return path


def test_report_end_to_end(tiny, random_weights):
    realdata = tiny / "realdata"
    _fake_realdata(realdata)
    out = tiny / "reports"
    report = run_report(_config(tiny, random_weights), tiny / "data", out, realdata, per_class=2, figure_objects=1)
    text = report.read_text()
    for needle in ("## Table 1", "### test_so3", "### test_partial_view", "## Real objects", "One-way ANOVA", "Dunnett", "87.22"):
        assert needle in text
    assert "Skipped" not in text
    assert text.count("| control vs |") == 2 and "| PointNet++ |" in text
    table = text[text.index("## Table 1") : text.index("## Robustness")]
    assert table.count("| PointNet |") == 1 and "floor: nothing graspable" in table
    for png in ("boxplot_per_class.png", "boxplot_all.png", "visual_test.png", "visual_noise.png"):
        assert (out / "figures" / png).stat().st_size > 10_000
    sha = random_weights.with_suffix(".json").read_text().split('"sha256": "')[-1][:16]
    assert sha in text
    assert "scores reused from the cache" not in text
    again = run_report(_config(tiny, random_weights), tiny / "data", out, realdata, per_class=2, figure_objects=1).read_text()
    assert again.count("scores reused from the cache") == 3
    assert again[again.index("## Table 1") : again.index("## Robustness")] == table


def test_report_without_realdata_says_so(tiny, random_weights):
    report = run_report(_config(tiny, random_weights), tiny / "data", tiny / "r2", tiny / "absent", per_class=1, figure_objects=1)
    assert "Skipped: `../shared/realdata` does not exist" in report.read_text()


def test_unknown_control_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('control = "nope"\n[[methods]]\nkey = "a"\nlabel = "A"\nweights = "a.pt"\n')
    with pytest.raises(ValueError, match="nope"):
        load_methods(path)


def test_an_averaged_checkpoint_is_not_reported_as_one_best_epoch():
    assert shipped_epochs({"epochs": 6}) == "best at epoch 6"
    assert shipped_epochs({"epochs": 7, "averaged_epochs": [3, 4, 5, 6, 7]}) == "mean of epochs 3–7"
    assert shipped_epochs({"epochs": 7, "averaged_epochs": [1, 3, 4]}) == "mean of epochs 1, 3, 4"
