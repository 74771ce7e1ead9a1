import numpy as np
import pytest
import torch

from model.data.cache import cached_subsets
from model.data.dataset import build_dataset, load_split
from model.evaluation.evaluate import EVAL_SETS, POSE_FOUND, as_metrics, evaluate_sets, segmenter_for, served_probabilities, table
from model.evaluation.predict import predict_graspable, score, split_probabilities
from model.export import export, pose_prior
from model.geometry.pose import SHARE_SLACK, UpPrior
from model.geometry.smoothing import MeshSmoothing
from model.network.dgcnn import DGCNNPartSeg


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 42-object data set and an untrained network exported for 256 points, with a pose prior."""
    root = tmp_path_factory.mktemp("evaluate")
    build_dataset(root, seed=0, per_class=7, variants=True)
    torch.manual_seed(0)
    weights = root / "tiny.pt"
    export(DGCNNPartSeg().eval(), weights, {"neighbourhood": {"method": "mesh", "alpha": 2.0}, "pose": pose_prior(root, 0)}, points=256)
    return root, weights


def test_evaluation_covers_test_and_every_variant_as_served(tiny):
    root, weights = tiny
    segmenter = segmenter_for(weights)
    results = evaluate_sets(segmenter, root)
    assert tuple(results) == (*EVAL_SETS, POSE_FOUND)
    for s in results.values():
        assert len(s.per_class) == 6 and 0.0 <= s.gmiou <= 100.0
    text = table(results)
    assert text.count("\n") == len(EVAL_SETS) + 2 and "| test_so3_orientation_any |" in text
    assert set(as_metrics(results)["test"]["class_miou"]) == {"bottle", "eyeglasses", "headphones", "knife", "mug", "scissors"}
    # every score is the one IoU of the service's own answer for that object
    split = load_split(root / "test.npz")
    served = np.stack([segmenter.segment(p, int(c)).labels for p, c in zip(split.points, split.class_ids, strict=True)])
    assert results["test"].gmiou == pytest.approx(score(served.astype(float), split.labels, split.class_ids).gmiou)


def test_scores_are_kept_by_sha256_and_recipe(tiny):
    root, weights = tiny
    segmenter = segmenter_for(weights)
    first = evaluate_sets(segmenter, root, ("test",))["test"]
    prefix = f"scores_{segmenter.card.sha256[:16]}_test_{load_split(root / 'test.npz').fingerprint()}"
    kept = list((root / "cache").glob(f"{prefix}_up_v1_snone_n{segmenter.graph}.npz"))
    assert len(kept) == 1
    np.savez(kept[0], per_object=np.zeros(42), class_ids=np.repeat(np.arange(6), 7))
    assert evaluate_sets(segmenter, root, ("test",))["test"].gmiou == 0.0
    # without the cache the set is scored again and the kept scores are refreshed
    assert evaluate_sets(segmenter, root, ("test",), use_cache=False)["test"].gmiou == pytest.approx(first.gmiou)
    assert evaluate_sets(segmenter, root, ("test",))["test"].gmiou == pytest.approx(first.gmiou)
    # views are another recipe, scored and kept under their own name
    evaluate_sets(segmenter, root, ("test",), views=2)
    assert len(list((root / "cache").glob(f"{prefix}_up_v2_snone_n{segmenter.graph}.npz"))) == 1
    # and so is another neighbourhood
    segmenter.graph = "tangent" if segmenter.graph == "delaunay" else "delaunay"
    evaluate_sets(segmenter, root, ("test",))
    assert len(list((root / "cache").glob(f"{prefix}_up_v1_snone_n*.npz"))) == 2


def test_network_only_drops_the_cards_smoothing(tiny, tmp_path):
    import json
    import shutil

    root, weights = tiny
    smoothed = tmp_path / "smoothed.pt"
    shutil.copy(weights, smoothed)
    card = json.loads(weights.with_suffix(".json").read_text())
    card["postprocess"] = {"smoothing": MeshSmoothing(k=20, blend=0.7).as_card()}
    smoothed.with_suffix(".json").write_text(json.dumps(card))
    served, alone = segmenter_for(smoothed), segmenter_for(smoothed, network_only=True)
    assert served.smoothing == MeshSmoothing(k=20, blend=0.7) and alone.smoothing is None
    split = load_split(root / "test.npz").take(np.arange(3))
    assert not np.allclose(served_probabilities(served, split), served_probabilities(alone, split), atol=1e-5)


def test_the_pose_prior_counts_the_training_split(tiny):
    root, _ = tiny
    card = {"pose": pose_prior(root, 0)}
    prior = UpPrior.from_card(card)
    assert UpPrior.from_card(card, with_share=False).share_range is None
    assert prior.weight == card["pose"]["likelihood_weight"]
    assert prior.share_slack == SHARE_SLACK and UpPrior.from_card({"pose": pose_prior(root, 0, 0.0)}).share_slack == 0.0
    counts = prior.rank_counts
    assert counts.shape == (6, 3) and counts.sum() == 30 and (counts.sum(axis=1) == 5).all()
    assert counts[0, 2] == 5  # bottles stand on their longest axis
    assert prior.share_range.shape == (6, 2) and (0 < prior.share_range[:, 0]).all()
    assert (prior.share_range[:, 0] <= prior.share_range[:, 1]).all() and (prior.share_range[:, 1] < 1).all()
    with pytest.raises(SystemExit, match="seed"):
        pose_prior(root, 1)


def test_split_probabilities_hand_back_the_cached_neighbours(tiny):
    root, _ = tiny
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    split = load_split(root / "test.npz")
    raw = split_probabilities(model, 20, "mesh", split, "test", root / "cache", 256)
    nbr = cached_subsets(split, "test", 256, 1, 20, "mesh", root / "cache").neighbours[:, 0]
    np.testing.assert_array_equal(raw.neighbours, nbr)
    mirrored = split_probabilities(model, 20, "mesh", split, "test", root / "cache", 256, view=np.diag([1.0, -1.0, 1.0]))
    assert mirrored.probs.shape == raw.probs.shape and not np.allclose(mirrored.probs, raw.probs, atol=1e-4)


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
