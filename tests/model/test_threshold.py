import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.threshold import LogitShift


def test_a_positive_offset_raises_only_its_class_probabilities():
    shift = LogitShift({"mug": 1.0})
    p = np.array([0.2, 0.45, 0.5, 0.9], dtype=np.float32)
    mug, knife = shift.apply(p, 4), shift.apply(p, 3)
    assert mug.dtype == np.float32 and np.all(mug > p) and np.array_equal(knife, p)
    assert mug[1] > 0.5  # 0.45 crosses the threshold: logit(0.45) + 1 > 0
    assert np.isclose(mug[2], 1 / (1 + np.exp(-1.0)))


def test_the_order_of_points_is_kept_and_extremes_stay_finite():
    out = LogitShift({"bottle": -2.0}).apply(np.array([0.0, 1.0, 0.3]), 0)
    assert np.all(np.isfinite(out)) and out[0] < out[2] < out[1]


def test_parse_reads_names_and_ids_and_refuses_what_it_cannot_read():
    assert LogitShift.parse("mug=1, 0=0.5").offsets == {"mug": 1.0, "bottle": 0.5}
    assert LogitShift.parse("mug=1,bottle=0.5").spec() == "mug=1,bottle=0.5"
    with pytest.raises(ValueError, match="NAME=OFFSET"):
        LogitShift.parse("mug")
    with pytest.raises(ValueError):
        LogitShift.parse("cup=1")


def test_the_card_records_offsets_by_class_name_and_refuses_unknown_ones():
    card = {"postprocess": {"logit_shift": {"offsets": {"mug": 1.0}, "source": "bench/postprocess.py"}}}
    assert LogitShift.from_card(card).offsets == {"mug": 1.0}
    assert LogitShift.from_card({}) is None and LogitShift.from_card({"postprocess": {"logit_shift": {"offsets": {}}}}) is None
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"logit_shift": {"offsets": {"cup": 1.0}}}})
