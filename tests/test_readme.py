"""The README's figures come from the weights card, so they cannot drift from what is shipped."""

import json
from pathlib import Path

from model.evaluation.evaluate import results_page, results_table

ROOT = Path(__file__).resolve().parent.parent
CARD = json.loads((ROOT / "weights" / "graspseg_dgcnn.json").read_text())


def test_the_readme_is_a_product_page_of_at_most_15_kb():
    assert len((ROOT / "README.md").read_bytes()) <= 15_000


def test_the_readme_results_table_is_the_cards():
    assert results_table(CARD["metrics"]) in (ROOT / "README.md").read_text()


def test_the_results_page_is_written_from_the_card():
    assert (ROOT / "docs" / "results.md").read_text() == results_page(CARD)


def test_the_readme_names_the_shipped_weights():
    assert CARD["sha256"] in (ROOT / "README.md").read_text()
