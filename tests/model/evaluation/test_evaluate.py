import numpy as np
import pytest
import torch

from model.data.dataset import build_dataset, load_split
from model.evaluation.evaluate import EVAL_SETS, POSE_FOUND, as_metrics, evaluate_sets, split_probabilities, table
from model.evaluation.predict import predict_graspable, score
from model.export import pose_prior
from model.geometry.pose import UpPrior
from model.geometry.smoothing import MeshSmoothing
from model.geometry.views import served_views
from model.network.dgcnn import DGCNNPartSeg
from model.training.data import cached_subsets


def test_evaluation_covers_test_and_every_variant(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=True)
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    results = evaluate_sets(model, 20, "mesh", tmp_path, points=256)
    assert tuple(results) == EVAL_SETS
    for s in results.values():
        assert len(s.per_class) == 6 and 0.0 <= s.gmiou <= 100.0
    text = table(results)
    assert text.count("\n") == len(EVAL_SETS) + 1 and "| test_so3 |" in text
    assert set(as_metrics(results)["test"]["class_miou"]) == {"bottle", "eyeglasses", "headphones", "knife", "mug", "scissors"}

    card = {"pose": pose_prior(tmp_path, 0)}
    prior = UpPrior.from_card(card)
    assert UpPrior.from_card(card, with_share=False).share_range is None
    counts = prior.rank_counts
    assert counts.shape == (6, 3) and counts.sum() == 30 and (counts.sum(axis=1) == 5).all()
    assert counts[0, 2] == 5  # bottles stand on their longest axis
    assert prior.share_range.shape == (6, 2) and (0 < prior.share_range[:, 0]).all()
    assert (prior.share_range[:, 0] <= prior.share_range[:, 1]).all() and (prior.share_range[:, 1] < 1).all()
    found = evaluate_sets(model, 20, "mesh", tmp_path, ("test_so3",), points=256, up_prior=prior)
    assert tuple(found) == ("test_so3", POSE_FOUND) and 0.0 <= found[POSE_FOUND].gmiou <= 100.0
    with pytest.raises(SystemExit, match="seed"):
        pose_prior(tmp_path, 1)

    # exported weights (a card with a sha256) have their scores kept, for the report to reuse
    card = {"sha256": "ab" * 32, "k": 20, "neighbourhood": {"method": "mesh"}}
    cached = evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card)
    assert cached["test"].gmiou == pytest.approx(results["test"].gmiou)
    kept = list((tmp_path / "cache").glob("scores_abababababababab_test_*_p256.npz"))
    assert len(kept) == 1
    np.savez(kept[0], per_object=np.zeros(30), class_ids=np.repeat(np.arange(6), 5))
    assert evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card)["test"].gmiou == 0.0
    # without the cache the set is scored again and the kept scores are refreshed
    fresh = evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card, use_cache=False)["test"]
    assert fresh.gmiou == pytest.approx(results["test"].gmiou)
    assert evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card)["test"].gmiou == pytest.approx(fresh.gmiou)
    # test-time views are scored apart from the network alone and cached under their own name
    viewed = evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card, views=2)["test"]
    assert viewed.gmiou > 0.0 and len(list((tmp_path / "cache").glob("scores_abababababababab_test_*_p256_v2.npz"))) == 1
    # so is a smoothing rule, applied to the network's probabilities over the cached neighbourhoods
    rule = MeshSmoothing(k=20, blend=0.7)
    smoothed = evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, card=card, smoothing=rule)["test"]
    assert len(list((tmp_path / "cache").glob(f"scores_abababababababab_test_*_p256_s{rule.tag()}.npz"))) == 1
    plain = evaluate_sets(model, 20, "mesh", tmp_path, ("test",), points=256, smoothing=rule)["test"]
    assert plain.gmiou == pytest.approx(smoothed.gmiou)
    split = load_split(tmp_path / "test.npz")
    raw = split_probabilities(model, 20, "mesh", split, "test", tmp_path / "cache", 256)
    served = split_probabilities(model, 20, "mesh", split, "test", tmp_path / "cache", 256, smoothing=rule).probs
    nbr = cached_subsets(split, "test", 256, 1, 20, "mesh", tmp_path / "cache").neighbours[:, 0]
    np.testing.assert_array_equal(raw.neighbours, nbr)  # the neighbours handed back are the ones cached
    np.testing.assert_allclose(served, rule.apply(raw.probs, raw.neighbours), atol=1e-6)
    assert np.abs(served - raw.probs).max() > 1e-5  # an untrained network's probabilities barely vary, so the moves are small


def test_perfect_scores_reach_100():
    labels = np.array([[0, 1, 1, 0]] * 2)
    s = score(labels.astype(float), labels, np.array([0, 4]))
    assert s.gmiou == 100.0


def test_predict_graspable_is_a_probability():
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    pts = np.random.default_rng(0).normal(size=(3, 64, 3)).astype(np.float32)
    nbr = np.random.default_rng(1).integers(0, 64, (3, 64, 20))
    p = predict_graspable(model, pts, np.array([0, 1, 2]), nbr, batch_size=2)
    assert p.shape == (3, 64) and ((0 <= p) & (p <= 1)).all()


def test_views_are_applied_in_the_network_frame_and_averaged():
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    pts = np.random.default_rng(0).normal(size=(2, 64, 3)).astype(np.float32)
    nbr = np.random.default_rng(1).integers(0, 64, (2, 64, 20))
    cls = np.array([0, 4])
    plain = predict_graspable(model, pts, cls, nbr)
    np.testing.assert_allclose(predict_graspable(model, pts, cls, nbr, views=(np.eye(3),)), plain, atol=1e-6)
    mirrored = predict_graspable(model, pts, cls, nbr, views=(np.diag([1.0, -1.0, 1.0]),))
    assert mirrored.shape == plain.shape and not np.allclose(mirrored, plain, atol=1e-4)
    two = predict_graspable(model, pts, cls, nbr, views=served_views(2))
    np.testing.assert_allclose(two, (plain + mirrored) / 2, atol=1e-6)
    with pytest.raises(ValueError, match="identity"):
        predict_graspable(model, pts, cls, nbr, up_prior=UpPrior.from_card({"pose": {}}), views=(np.diag([1.0, -1.0, 1.0]),))


def test_views_with_the_pose_found_start_from_its_labels():
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    pts = np.random.default_rng(0).normal(size=(2, 64, 3)).astype(np.float32)
    nbr = np.random.default_rng(1).integers(0, 64, (2, 64, 20))
    cls, prior = np.array([0, 4]), UpPrior.from_card({"pose": {}})
    one = predict_graspable(model, pts, cls, nbr, up_prior=prior)
    four = predict_graspable(model, pts, cls, nbr, up_prior=prior, views=served_views(4))
    assert four.shape == one.shape and not np.allclose(four, one, atol=1e-4)
