"""The Makefile's export defaults agree with the shipped card, so `make export` rebuilds what is
served (the deploy image tags are held to the card in tests/deploy)."""

import json
import re
from pathlib import Path

from model.geometry.cap_step import CapStep
from model.geometry.end_check import EndCheck
from model.geometry.end_segment import EndSegment
from model.geometry.guard_step import GuardStep
from model.geometry.pose import BodyAxisRule, LieFlatRule, parse_class_weights
from model.geometry.resample import Fills
from model.geometry.width_step import WidthStep
from model.threshold import LogitShift

ROOT = Path(__file__).resolve().parent.parent
CARD = json.loads((ROOT / "weights" / "graspseg_dgcnn.json").read_text())


def makefile_default(name: str) -> str:
    found = re.search(rf"^{name} \?= (.*)$", (ROOT / "Makefile").read_text(), re.MULTILINE)
    assert found, f"the Makefile sets no default for {name}"
    return found.group(1).strip()


def test_make_export_records_the_shipped_version():
    assert makefile_default("VERSION") == CARD["version"]


def test_make_export_serves_the_shipped_logit_shift():
    assert LogitShift.parse(makefile_default("SHIFT")) == LogitShift.from_card(CARD)


def test_make_export_serves_the_shipped_end_segment():
    assert EndSegment.parse(makefile_default("END_SEGMENT")) == EndSegment.from_card(CARD)


def test_make_export_serves_the_shipped_end_check_with_its_margin_tail_and_ratio():
    assert EndCheck.parse(makefile_default("END_CHECK")) == EndCheck.from_card(CARD)


def test_make_export_serves_the_shipped_width_step_with_its_window_and_band():
    assert WidthStep.parse(makefile_default("WIDTH_STEP")) == WidthStep.from_card(CARD)


def test_make_export_serves_the_shipped_guard_step_with_its_slice_and_factor():
    assert GuardStep.parse(makefile_default("GUARD_STEP")) == GuardStep.from_card(CARD)


def test_make_export_serves_the_shipped_cap_step_with_its_window_and_band():
    assert CapStep.parse(makefile_default("CAP_STEP")) == CapStep.from_card(CARD)


def test_make_export_serves_the_shipped_up_axis_weights():
    assert parse_class_weights(makefile_default("POSE_WEIGHTS")) == CARD["pose"].get("class_likelihood_weight", {})


def test_make_export_serves_the_shipped_body_axis_classes():
    assert BodyAxisRule.parse(makefile_default("BODY_AXIS")) == BodyAxisRule.from_card(CARD["pose"].get("body_axis"))


def test_make_export_serves_the_shipped_lie_flat_classes():
    assert LieFlatRule.parse(makefile_default("LIE_FLAT")) == LieFlatRule.from_card(CARD["pose"].get("lie_flat"))


def test_make_export_serves_the_shipped_share_slack():
    assert float(makefile_default("SHARE_SLACK")) == CARD["pose"]["graspable_share_slack"]


def test_make_export_serves_the_shipped_fills():
    given = makefile_default("FILLS")
    assert Fills.parse("" if given == "none" else given) == (Fills.from_card(CARD) or Fills())
