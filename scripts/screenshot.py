"""docs/viewer.png: the viewer page with examples/mug.ply segmented, in headless Debian chromium.

    python scripts/screenshot.py [--out docs/viewer.png]    # `make screenshot`

Starts the service with the shipped weights on loopback, opens the page at 1280 x 720, uploads
the example mug as a mug and saves the page once the answer is drawn. The browser tests
(tests/app/test_viewer.py) launch chromium the same way.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import soak  # noqa: E402  (the server helpers)

# Playwright's own browser download cannot run here: Debian's chromium package is driven instead.
# SwiftShader gives headless chromium WebGL without a GPU.
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def chromium_path() -> str | None:
    """Debian's chromium (``apt-get install chromium``), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def launch_browser(playwright):
    """Headless chromium for the viewer: Debian's package, WebGL by SwiftShader."""
    return playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)


def segment_in_page(page, base: str, file: Path, class_name: str, labels: Path | None = None, key: str | None = None) -> None:
    """Open the viewer, upload ``file`` as ``class_name`` and wait until the answer is drawn."""
    from playwright.sync_api import expect

    page.goto(f"{base}/")
    expect(page.locator("#class option")).to_have_count(6)
    if key:
        page.fill("#apikey", key)
    page.set_input_files("#file", str(file))
    if labels is not None:
        page.set_input_files("#labels", str(labels))
    page.select_option("#class", class_name)
    page.click("#submit")
    page.locator("#result").wait_for(state="visible", timeout=60_000)


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "viewer.png")
    args = parser.parse_args(argv)
    if chromium_path() is None:
        raise SystemExit("chromium is not installed: apt-get install chromium")
    port = soak.free_port()
    server = soak.start_server(None, port)
    try:
        with sync_playwright() as playwright:
            browser = launch_browser(playwright)
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            segment_in_page(page, f"http://127.0.0.1:{port}", ROOT / "examples" / "mug.ply", "mug")  # warm-up
            segment_in_page(page, f"http://127.0.0.1:{port}", ROOT / "examples" / "mug.ply", "mug")
            page.wait_for_timeout(500)  # a few animation frames
            page.screenshot(path=str(args.out))
            browser.close()
    finally:
        server.terminate()
        server.wait(30)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
