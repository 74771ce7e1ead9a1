"""A release's settings written outside the card (the Makefile's export defaults, the deploy
image tags) agree with the shipped card, so `make export` rebuilds what is served and a
deployment pulls the image of the weights it documents."""

import json
import re
from pathlib import Path

import pytest

from model.geometry.end_segment import EndSegment
from model.threshold import LogitShift

ROOT = Path(__file__).resolve().parent.parent
CARD = json.loads((ROOT / "weights" / "graspseg_dgcnn.json").read_text())
DEPLOY_IMAGES = ["deploy/k8s/base/deployment.yaml", "deploy/k8s/batch/job.yaml", "deploy/k8s/overlays/example/kustomization.yaml"]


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


@pytest.mark.parametrize("manifest", DEPLOY_IMAGES)
def test_the_deploy_manifests_pull_the_shipped_version(manifest: str):
    tags = re.findall(r"(?:graspseg:|newTag: )(\S+)", (ROOT / manifest).read_text())
    assert tags and set(tags) == {CARD["version"]}
