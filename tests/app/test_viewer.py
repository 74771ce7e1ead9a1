"""The viewer page in a real browser: headless Debian chromium driven by Playwright, against a
real server with the shipped weights and an API key. Skipped only where chromium is missing
(`.ci/run` installs it)."""

import importlib.util
import io
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.conftest import EXAMPLES, ROOT, soak

spec = importlib.util.spec_from_file_location("screenshot", ROOT / "scripts" / "screenshot.py")
shots = importlib.util.module_from_spec(spec)
spec.loader.exec_module(shots)

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = [
    pytest.mark.slow,  # a real server and a browser
    pytest.mark.skipif(shots.chromium_path() is None, reason="apt-get install chromium"),
]
KEY = "viewer-test-key"
RED, YELLOW = np.array([224, 36, 42]), np.array([242, 194, 27])


@pytest.fixture(scope="module")
def server():
    port = soak.free_port()
    proc = soak.start_server(None, port, {"GRASPSEG_API_KEY": KEY})
    yield f"http://127.0.0.1:{port}"
    proc.terminate()
    proc.wait(30)


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as playwright:
        b = shots.launch_browser(playwright)
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    """A fresh page that records console errors, page errors and every request's host."""
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    page.problems, page.hosts = [], set()
    page.on("console", lambda m: page.problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: page.problems.append(str(e)))
    page.on("request", lambda r: page.hosts.add(r.url.split("/")[2]))
    yield page
    page.close()


def with_key(page):
    page.fill("#apikey", KEY)


def api(server: str, files: dict, class_id: str) -> httpx.Response:
    return httpx.post(f"{server}/segment", data={"class_id": class_id}, files=files, headers={"X-API-Key": KEY}, timeout=120)


def canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.locator("canvas").screenshot())).convert("RGB")).reshape(-1, 3).astype(int)


def near(pixels: np.ndarray, colour: np.ndarray) -> int:
    return int((np.abs(pixels - colour).sum(axis=1) < 40).sum())


def test_the_page_loads_from_the_service_alone_with_no_console_errors(page, server):
    for path in ("/", "/viewer"):
        response = page.goto(f"{server}{path}")
        assert response.status == 200 and "default-src 'self'" in response.headers["content-security-policy"]
        playwright_api.expect(page.locator("#class option")).to_have_count(6)
    assert page.locator("#class option").first.get_attribute("value") == "bottle"
    assert page.problems == [] and page.hosts == {server.split("/")[2]}


def test_every_control_has_a_label_and_the_keyboard_reaches_it(page, server):
    page.goto(f"{server}/")
    for control in page.locator("input, select").all():
        ident = control.get_attribute("id")
        wrapped = control.evaluate_handle("e => e.closest('label')").as_element() is not None
        assert page.locator(f"label[for='{ident}']").count() == 1 or wrapped, ident
    reached = set()
    for _ in range(14):
        page.keyboard.press("Tab")
        reached.add(page.evaluate("() => document.activeElement.id"))
    assert {"file", "class", "labels", "any", "views", "apikey", "submit"} <= reached, reached


def test_a_mug_is_drawn_with_graspable_red_and_yellow_points(page, server):
    shots.segment_in_page(page, server, EXAMPLES / "mug.ply", "mug", key=KEY)
    page.wait_for_timeout(300)
    pixels = canvas_pixels(page)
    assert near(pixels, RED) > 50 and near(pixels, YELLOW) > 500, (near(pixels, RED), near(pixels, YELLOW))
    assert "2048" in page.text_content("#r-points")
    expected = api(server, {"file": ("mug.ply", (EXAMPLES / "mug.ply").read_bytes())}, "mug").json()
    assert expected["model"]["sha256"] in page.text_content("#r-model")
    assert page.problems == []


def test_the_knife_iou_shown_is_the_apis(page, server):
    shots.segment_in_page(page, server, EXAMPLES / "knife.npy", "knife", labels=EXAMPLES / "knife_labels.txt", key=KEY)
    files = {
        "file": ("knife.npy", (EXAMPLES / "knife.npy").read_bytes()),
        "labels": ("l.txt", (EXAMPLES / "knife_labels.txt").read_bytes()),
    }
    iou = api(server, files, "knife").json()["iou"]
    assert page.text_content("#r-iou").startswith(f"{100 * iou['mean']:.2f} %")
    assert f"IoU {100 * iou['mean']:.2f} %" in page.text_content("#status")


def test_a_bad_file_and_a_missing_key_show_the_apis_detail(page, server, tmp_path):
    bad = tmp_path / "broken.ply"
    bad.write_bytes((EXAMPLES / "mug.ply").read_bytes()[:400])
    detail = api(server, {"file": ("broken.ply", bad.read_bytes())}, "mug").json()["detail"]
    page.goto(f"{server}/")
    with_key(page)
    page.set_input_files("#file", str(bad))
    page.select_option("#class", "mug")
    page.click("#submit")
    playwright_api.expect(page.locator("#status")).to_have_text(f"Error 400: {detail}")
    page.fill("#apikey", "")
    page.set_input_files("#file", str(EXAMPLES / "mug.ply"))
    page.click("#submit")
    playwright_api.expect(page.locator("#status")).to_contain_text("Error 401: send the API key")


def test_a_narrow_window_keeps_everything_inside_it(browser, server):
    page = browser.new_page(viewport={"width": 400, "height": 800})
    page.goto(f"{server}/")
    playwright_api.expect(page.locator("#class option")).to_have_count(6)
    for selector in ("#controls", "#canvas-holder", "#submit"):
        box = page.locator(selector).bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 400 + 0.5, (selector, box)
    page.close()


def test_no_request_leaves_the_host_even_with_a_result(page, server):
    shots.segment_in_page(page, server, EXAMPLES / "mug.ply", "mug", key=KEY)
    assert page.hosts == {server.split("/")[2]}
    assert Path(ROOT / "app" / "static" / "vendor" / "three" / "LICENSE").read_text().startswith("The MIT License")
