"""The dashboard in a real browser: Debian's headless Chromium loads it from a server on 127.0.0.1, and the
screenshot must show the panels' lines and the red mark of a regression, not only HTML that parses."""

import functools
import http.server
import shutil
import subprocess
import threading
import urllib.request

import numpy as np
import pytest
from PIL import Image

from sphere_tools import dashboard, history

ORDER = ["a" * 40, "b" * 40, "c" * 40]


def _row(commit, scene, psnr, engine="simd"):
    m = dict.fromkeys(history.TOLERANCE, 1.0)
    m.update(psnr=psnr, interior_psnr=psnr, flip=0.01, ssim=0.99)
    date = f"2026-12-1{ORDER.index(commit)}T00:00:00+00:00"
    return {
        "commit": commit,
        "commit_date": date,
        "scene": scene,
        "engine": engine,
        "precision": "f64",
        "metrics": m,
        "render_seconds": 0.5,
        "wall_time": 0.4,
    }


@pytest.fixture
def site(tmp_path):
    rows = [_row(c, "torus", 40.0 + i * 0.1) for i, c in enumerate(ORDER)]
    rows += [_row(c, "sphere", v) for c, v in zip(ORDER, [45.0, 45.0, 43.0])]  # a regression at the newest
    rows += [_row(c, "sphere", 44.0, engine="baseline") for c in ORDER]
    rows.append({"commit": ORDER[0], "scene": "sphere", "engine": "simd", "precision": "f32", "note": "no --precision"})
    index = dashboard.write(rows, tmp_path / "site", order=ORDER)
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(index.parent))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}", index.parent
    server.shutdown()


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "Debian's chromium is missing: ./tools/test installs it (apt-get install chromium)"
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]


def test_the_browser_draws_the_panels_and_marks_the_regression(site, tmp_path):
    url, _ = site
    shot = tmp_path / "shot.png"

    def pixels(page):
        cmd = [*_chromium(), "--window-size=1500,1100", f"--screenshot={shot}", f"{url}/{page}"]
        subprocess.run(cmd, capture_output=True, timeout=120, check=True)
        return np.asarray(Image.open(shot).convert("RGB")).astype(int)

    def count(px, rgb, tol=40):
        return int((np.abs(px - np.array(rgb)).sum(axis=-1) < tol).sum())

    blue, orange, red = (0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E), (0xFF, 0x00, 0x00)
    px = pixels("index.html")
    counts = count(px, blue), count(px, orange), count(px, red)
    # Lines and points of two series (antialiased 1-pixel lines: ~100 pixels of the exact colour each), and the
    # regression's red x; a commit page, with no panel, has none of these colours.
    assert counts[0] > 60 and counts[1] > 60 and counts[2] > 40, counts
    px = pixels(f"commits/{ORDER[0]}.html")
    assert count(px, blue) + count(px, orange) + count(px, red) < 10
    # The page lists the drift at the newest commit in red text too.
    dom = subprocess.run(
        [*_chromium(), "--dump-dom", f"{url}/index.html"], capture_output=True, text=True, timeout=120, check=True
    ).stdout
    assert "drift sphere/simd/f64 psnr" in dom and dom.count("<svg") == 2


def test_every_point_links_to_its_commits_page(site):
    url, root = site
    text = (root / "index.html").read_text()
    for c in ORDER:
        assert f"commits/{c}.html#sphere-simd-f64" in text
        with urllib.request.urlopen(f"{url}/commits/{c}.html") as page:
            body = page.read().decode()
        assert 'id="sphere-simd-f64"' in body and 'id="torus-simd-f64"' in body
    first = (root / "commits" / f"{ORDER[0]}.html").read_text()
    assert "no --precision" in first  # a render the build could not make, with its note
    assert (root / "times.html").exists() and "noisy" in (root / "times.html").read_text()
