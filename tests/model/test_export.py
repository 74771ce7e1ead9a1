import json
import warnings

import pytest
import torch

from model.export import example_inputs, export, main, training_lineage
from model.geometry.cap_step import CapStep
from model.geometry.end_check import EndCheck
from model.geometry.guard_step import GuardStep
from model.geometry.pose import BODY_AXIS_MAX_RATIO, LIE_FLAT_MAX_RATIO, BodyAxisRule, LieFlatRule
from model.geometry.width_step import WidthStep
from model.inference import Segmenter
from model.network.dgcnn import DGCNNPartSeg
from model.weights import WeightsError, load_torchscript


def test_exports_match_eager_and_card_is_complete(random_weights):
    scripted, card = load_torchscript(random_weights)
    torch.manual_seed(0)
    eager = DGCNNPartSeg().eval()  # same seed as the fixture, so the same weights
    inputs = example_inputs(2048, 20, seed=5)
    with torch.inference_mode():
        ref = eager(*inputs)
        assert (scripted(*inputs) - ref).abs().max() < 1e-5
        program = torch.export.load(str(random_weights.with_suffix(".pt2")))
        assert (program.module()(*inputs) - ref).abs().max() < 1e-5
    for key in ("classes", "points", "k", "neighbourhood", "torch_version", "sha256", "pt2_sha256"):
        assert key in card
    assert card["points"] == 2048 and card["k"] == 20 and len(card["classes"]) == 6


def test_loading_prints_no_deprecation_warnings(random_weights):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_torchscript(random_weights)
    assert not [w for w in caught if "jit" in str(w.message).lower() or "torchscript" in str(w.message).lower()]


def test_tampered_file_is_refused(random_weights, tmp_path):
    bad = tmp_path / "bad.pt"
    data = bytearray(random_weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    bad.with_suffix(".json").write_text(random_weights.with_suffix(".json").read_text())
    with pytest.raises(WeightsError, match="sha256"):
        load_torchscript(bad)
    with pytest.raises(WeightsError, match="does not exist"):
        load_torchscript(tmp_path / "missing.pt")
    (tmp_path / "nocard.pt").write_bytes(random_weights.read_bytes())
    with pytest.raises(WeightsError, match="card"):
        load_torchscript(tmp_path / "nocard.pt")
    card = json.loads(random_weights.with_suffix(".json").read_text())
    assert len(card["sha256"]) == 64


def test_the_card_accounts_for_every_run_in_a_chain_of_fine_tunes(tmp_path):
    base, first = tmp_path / "base.pt", tmp_path / "first.pt"
    torch.save({"epoch": 7, "elapsed": 300.4, "config": {"name": "base", "init_from": str(tmp_path / "gone.pt")}}, base)
    torch.save({"epoch": 3, "elapsed": 100.0, "config": {"name": "first", "init_from": str(base)}}, first)
    chain = training_lineage({"name": "second", "init_from": str(first)})
    assert [stage.get("config", {}).get("name") for stage in chain] == ["first", "base", None]
    assert [stage.get("epochs") for stage in chain] == [4, 8, None]
    assert chain[1]["wall_time_s"] == 300 and "not on disk" in chain[2]["missing"]
    assert training_lineage({"name": "from scratch"}) == []


@pytest.mark.parametrize("text", ["20,0.7", "k20,0.7,1", "20,1.5,1"])
def test_a_malformed_smoothing_rule_is_refused_before_anything_is_loaded(text, tmp_path, capsys):
    with pytest.raises(SystemExit):
        main([str(tmp_path / "missing.pt"), "--smoothing", text])
    assert "K,BLEND,ROUNDS" in capsys.readouterr().err


def test_a_card_that_is_not_json_is_refused_with_its_path(tmp_path):
    weights = tmp_path / "w.pt"
    weights.write_bytes(b"x")
    weights.with_suffix(".json").write_text("{not json")
    with pytest.raises(WeightsError, match="w.json is not valid JSON"):
        load_torchscript(weights)


def test_exported_weights_are_exported_again_with_their_card_and_without_metrics(random_weights, tmp_path, capsys):
    old_scripted, old = load_torchscript(random_weights)
    out = tmp_path / "again.pt"
    main([str(random_weights), "--out", str(out), "--version", "9.9.9"])
    assert "current network code" in capsys.readouterr().out
    scripted, card = load_torchscript(out)
    assert card["version"] == "9.9.9" and card["rescripted_from"] == {"version": old["version"], "sha256": old["sha256"]}
    assert card["neighbourhood"] == old["neighbourhood"] and "metrics" not in card
    inputs = example_inputs(2048, 20, seed=6)
    with torch.inference_mode():
        assert torch.equal(scripted(*inputs), old_scripted(*inputs))  # the same parameters, the same code here


def test_a_logit_shift_is_recorded_in_the_card_and_none_removes_it(random_weights, tmp_path, capsys):
    shifted, cleared = tmp_path / "shifted.pt", tmp_path / "cleared.pt"
    main([str(random_weights), "--out", str(shifted), "--version", "9.9.9", "--logit-shift", "mug=1,0=0.5"])
    card = json.loads(shifted.with_suffix(".json").read_text())
    assert card["postprocess"]["logit_shift"]["offsets"] == {"mug": 1.0, "bottle": 0.5}
    main([str(shifted), "--out", str(cleared), "--version", "9.9.10", "--logit-shift", "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["postprocess"]["logit_shift"]["offsets"] == {}
    with pytest.raises(SystemExit):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), "--logit-shift", "cup=1"])
    assert "NAME=OFFSET pairs" in capsys.readouterr().err


def test_end_segment_classes_are_recorded_in_the_card_and_none_removes_them(random_weights, tmp_path, capsys):
    ended, cleared = tmp_path / "ended.pt", tmp_path / "cleared.pt"
    main([str(random_weights), "--out", str(ended), "--version", "9.9.9", "--end-segment", "knife"])
    card = json.loads(ended.with_suffix(".json").read_text())
    assert card["postprocess"]["end_segment"]["classes"] == ["knife"]
    main([str(ended), "--out", str(cleared), "--version", "9.9.10", "--end-segment", "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["postprocess"]["end_segment"]["classes"] == []
    with pytest.raises(SystemExit):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), "--end-segment", "spoon"])
    assert "class names such as knife" in capsys.readouterr().err


def test_per_class_fills_are_recorded_in_the_card_and_none_removes_them(random_weights, tmp_path, capsys):
    from model.geometry.resample import Fills

    filled, cleared = tmp_path / "filled.pt", tmp_path / "cleared.pt"
    main([str(random_weights), "--out", str(filled), "--version", "9.9.9", "--fills", "mug=4,bottle=2"])
    assert json.loads(filled.with_suffix(".json").read_text())["fills"]["counts"] == {"bottle": 2, "mug": 4}
    assert Segmenter.from_file(filled).fills == Fills({"bottle": 2, "mug": 4})
    main([str(filled), "--out", str(cleared), "--version", "9.9.10", "--fills", "none"])
    assert "fills" not in json.loads(cleared.with_suffix(".json").read_text())
    assert Segmenter.from_file(cleared).fills is None
    with pytest.raises(SystemExit):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), "--fills", "mug=9"])
    assert "NAME=COUNT pairs" in capsys.readouterr().err


def test_the_upsampling_is_recorded_in_the_card_and_kept_when_not_given(random_weights, tmp_path, capsys):
    interpolating, kept = tmp_path / "interpolating.pt", tmp_path / "kept.pt"
    main([str(random_weights), "--out", str(interpolating), "--version", "9.9.9", "--upsample", "interpolate"])
    assert json.loads(interpolating.with_suffix(".json").read_text())["upsample"] == "interpolate"
    main([str(interpolating), "--out", str(kept), "--version", "9.9.10"])
    assert json.loads(kept.with_suffix(".json").read_text())["upsample"] == "interpolate"
    with pytest.raises(SystemExit):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), "--upsample", "nearest"])
    assert "invalid choice" in capsys.readouterr().err


POSE = {"up_rank_counts": {"knife": [9, 1, 0], "mug": [1, 2, 9]}, "likelihood_weight": 300.0, "source": "a test"}


@pytest.fixture
def posed(tmp_path):
    """Exported weights whose card has a pose prior (``POSE``), for the options that change it."""
    path = tmp_path / "posed.pt"
    torch.manual_seed(0)
    export(DGCNNPartSeg().eval(), path, {"neighbourhood": {"method": "mesh", "alpha": 2.0}, "pose": POSE})
    return path


def test_per_class_up_axis_weights_are_recorded_in_the_card_and_none_removes_them(posed, tmp_path, capsys):
    pose, weighted, cleared = POSE, tmp_path / "weighted.pt", tmp_path / "cleared.pt"
    main([str(posed), "--out", str(weighted), "--version", "9.9.9", "--pose-weights", "knife=0,mug=100"])
    card = json.loads(weighted.with_suffix(".json").read_text())
    assert card["pose"] == {**pose, "class_likelihood_weight": {"knife": 0.0, "mug": 100.0}}
    served = Segmenter.from_file(weighted).up_prior
    assert (served.weight_for(3), served.weight_for(4), served.weight_for(0)) == (0.0, 100.0, 300.0)
    main([str(weighted), "--out", str(cleared), "--version", "9.9.10", "--pose-weights", "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["pose"] == pose
    with pytest.raises(SystemExit):
        main([str(posed), "--out", str(tmp_path / "bad.pt"), "--pose-weights", "knife=-1"])
    assert "NAME=WEIGHT pairs" in capsys.readouterr().err


def test_per_class_up_axis_weights_need_a_card_with_a_pose_prior(random_weights, tmp_path):
    with pytest.raises(SystemExit, match="no pose prior"):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), "--pose-weights", "knife=0"])


def test_body_axis_classes_are_recorded_in_the_pose_prior_and_none_removes_them(posed, tmp_path, capsys):
    pose, axed, cleared = POSE, tmp_path / "axed.pt", tmp_path / "cleared.pt"
    main([str(posed), "--out", str(axed), "--version", "9.9.9", "--body-axis", "mug"])
    section = json.loads(axed.with_suffix(".json").read_text())["pose"]["body_axis"]
    assert section["classes"] == ["mug"] and section["max_ratio"] == BODY_AXIS_MAX_RATIO
    assert Segmenter.from_file(axed).up_prior.body_axis == BodyAxisRule(frozenset({"mug"}))
    main([str(axed), "--out", str(cleared), "--version", "9.9.10", "--body-axis", "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["pose"] == pose
    assert Segmenter.from_file(cleared).up_prior.body_axis is None
    with pytest.raises(SystemExit):
        main([str(posed), "--out", str(tmp_path / "bad.pt"), "--body-axis", "cup"])
    assert "class names such as mug" in capsys.readouterr().err


def test_lie_flat_classes_are_recorded_in_the_pose_prior_and_none_removes_them(posed, tmp_path, capsys):
    pose, flat, cleared = POSE, tmp_path / "flat.pt", tmp_path / "cleared.pt"
    main([str(posed), "--out", str(flat), "--version", "9.9.9", "--lie-flat", "knife"])
    section = json.loads(flat.with_suffix(".json").read_text())["pose"]["lie_flat"]
    assert section["classes"] == ["knife"] and section["max_ratio"] == LIE_FLAT_MAX_RATIO
    assert Segmenter.from_file(flat).up_prior.lie_flat == LieFlatRule(frozenset({"knife"}))
    main([str(flat), "--out", str(cleared), "--version", "9.9.10", "--lie-flat", "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["pose"] == pose
    assert Segmenter.from_file(cleared).up_prior.lie_flat is None
    with pytest.raises(SystemExit):
        main([str(posed), "--out", str(tmp_path / "bad.pt"), "--lie-flat", "spoon"])
    assert "class names such as knife" in capsys.readouterr().err


def test_the_share_slack_is_recorded_in_the_pose_prior_and_kept_when_not_given(posed, tmp_path, capsys):
    slack, kept = tmp_path / "slack.pt", tmp_path / "kept.pt"
    assert Segmenter.from_file(posed).up_prior.share_slack == 0.0  # cards written before the slack
    main([str(posed), "--out", str(slack), "--version", "9.9.9", "--share-slack", "0.2"])
    assert json.loads(slack.with_suffix(".json").read_text())["pose"]["graspable_share_slack"] == 0.2
    main([str(slack), "--out", str(kept), "--version", "9.9.10"])
    assert Segmenter.from_file(kept).up_prior.share_slack == 0.2
    with pytest.raises(SystemExit):
        main([str(posed), "--out", str(tmp_path / "bad.pt"), "--share-slack", "1.5"])
    assert "slack must be in [0, 1)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("rule", "name", "unknown"),
    [(CapStep, "bottle", "jar"), (EndCheck, "knife", "spoon"), (WidthStep, "knife", "spoon"), (GuardStep, "knife", "spoon")],
)
def test_class_rules_are_recorded_with_their_settings_and_none_removes_them(rule, name, unknown, random_weights, tmp_path, capsys):
    flag, key = "--" + rule.CARD_KEY.replace("_", "-"), rule.CARD_KEY
    stepped, kept, cleared = tmp_path / "stepped.pt", tmp_path / "kept.pt", tmp_path / "cleared.pt"
    main([str(random_weights), "--out", str(stepped), "--version", "9.9.9", flag, name])
    recorded = json.loads(stepped.with_suffix(".json").read_text())["postprocess"][key]
    assert {k: v for k, v in recorded.items() if k != "source"} == rule((name,)).as_card()  # every setting at its default
    main([str(stepped), "--out", str(kept), "--version", "9.9.10"])  # exported again: the card's rule kept
    assert json.loads(kept.with_suffix(".json").read_text())["postprocess"][key]["classes"] == [name]
    main([str(stepped), "--out", str(cleared), "--version", "9.9.11", flag, "none"])
    assert json.loads(cleared.with_suffix(".json").read_text())["postprocess"][key]["classes"] == []
    with pytest.raises(SystemExit):
        main([str(random_weights), "--out", str(tmp_path / "bad.pt"), flag, unknown])
    assert f"class names such as {name}" in capsys.readouterr().err
