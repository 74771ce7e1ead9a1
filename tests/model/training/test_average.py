import json

import pytest
import torch

from model.data.dataset import build_dataset
from model.export import main as export_main
from model.geometry.smoothing import SERVED_SMOOTHING, MeshSmoothing
from model.network.build import build_network
from model.training.average import AverageError, average_snapshots, average_weights, main
from model.training.config import load_config
from model.training.train import train
from tests.model.training.test_train import TINY


def test_weights_are_averaged_and_counters_taken_from_the_last():
    first = {"w": torch.tensor([1.0, 2.0]), "bn.num_batches_tracked": torch.tensor(3)}
    second = {"w": torch.tensor([3.0, 6.0]), "bn.num_batches_tracked": torch.tensor(5)}
    mean = average_weights([first, second])
    assert torch.equal(mean["w"], torch.tensor([2.0, 4.0]))
    assert mean["bn.num_batches_tracked"].item() == 5 and not mean["bn.num_batches_tracked"].is_floating_point()


def test_different_networks_are_refused():
    with pytest.raises(AverageError, match="one run"):
        average_weights([{"w": torch.zeros(2)}, {"w": torch.zeros(3)}])
    with pytest.raises(AverageError, match="one run"):
        average_weights([{"w": torch.zeros(2)}, {"v": torch.zeros(2)}])
    with pytest.raises(AverageError, match="no snapshots"):
        average_weights([])


def test_a_runs_epochs_average_into_a_loadable_scored_checkpoint(tmp_path, capsys):
    build_dataset(tmp_path / "data", seed=0, per_class=7, variants=False)
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(TINY)
    run = train(load_config(cfg_path), tmp_path / "runs", tmp_path / "data", max_steps=2)
    paths = [run / "epochs" / "epoch_01.pt", run / "epochs" / "epoch_02.pt"]
    state = average_snapshots(paths)
    assert state["averaged_epochs"] == [1, 2] and state["epoch"] == 1
    a, b = (torch.load(p, weights_only=False)["model"] for p in paths)
    key = next(k for k, v in a.items() if v.is_floating_point() and not torch.equal(v, b[k]))
    assert torch.allclose(state["model"][key], (a[key] + b[key]) / 2)
    build_network(state["config"]).load_state_dict(state["model"])

    main([*map(str, paths), "--out", str(tmp_path / "average.pt"), "--data", str(tmp_path / "data")])
    printed = capsys.readouterr().out
    saved = torch.load(tmp_path / "average.pt", weights_only=False)
    assert f"validation gmIoU {saved['best']:.2f}" in printed and 0.0 <= saved["best"] <= 100.0

    export_main([str(tmp_path / "average.pt"), "--out", str(tmp_path / "weights" / "avg.pt"), "--data", str(tmp_path / "data")])
    card = json.loads((tmp_path / "weights" / "avg.json").read_text())
    training = card["training"]
    assert training["averaged_epochs"] == [1, 2] and training["best_val_gmiou"] == round(saved["best"], 2)
    assert MeshSmoothing.from_card(card) == SERVED_SMOOTHING  # export records the served rule by default
    plain = [str(tmp_path / "average.pt"), "--out", str(tmp_path / "plain.pt"), "--data", str(tmp_path / "data"), "--smoothing", "none"]
    export_main(plain)
    assert "postprocess" not in json.loads((tmp_path / "plain.json").read_text())
