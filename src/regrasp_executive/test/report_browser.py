"""Open a session report in headless Chromium and check its pictures on the screenshot.

The report's picture board has a fixed layout (regrasp_executive.core.report.board_layout,
also embedded in the page as JSON): every picture is checked where the page put it, on the
screenshot's pixels -- it loaded (the region shows the picture file's own pixels) and it
is not blank (it differs from the page's white and is not one flat color).
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

INSTALL = "sudo apt-get install -y chromium   (scripts/setup.sh --with-tests installs it)"


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise AssertionError(f"no Chromium to open the report in: {INSTALL}")


def layout_of(html: Path) -> dict:
    m = re.search(r"<script type='application/json' id='layout'>(.*?)</script>", html.read_text(), re.S)
    assert m, f"{html} has no picture layout"
    return json.loads(m.group(1))


def screenshot(html: Path, out_png: Path, width: int = 1400, timeout: float = 180.0) -> np.ndarray:
    """The page rendered by headless Chromium at device scale 1, as an RGB array."""
    from PIL import Image
    height = int(layout_of(html)["_height"][3]) + 100
    profile = out_png.parent / "chromium-profile"
    cmd = [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--force-device-scale-factor=1", f"--user-data-dir={profile}", f"--window-size={width},{height}",
           f"--screenshot={out_png}", html.resolve().as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0 and out_png.exists(), f"chromium failed ({r.returncode}): {r.stderr[-2000:]}"
    return np.asarray(Image.open(out_png).convert("RGB"))


def check_pictures(html: Path, shot: np.ndarray, names: list[str]) -> dict:
    """For each picture name: its region of the screenshot shows its own file (mean absolute
    difference to the file, scaled to the region, below 12 of 255) and is not blank. Returns
    {name: mean difference}."""
    from PIL import Image
    layout = layout_of(html)
    page = html.read_text()
    out = {}
    for name in names:
        assert name in layout, f"no {name} on the page"
        x, y, w, h = layout[name]
        m = re.search(rf"<img id='{re.escape(name)}' src='([^']+)'", page)
        assert m, f"no <img> {name}"
        region = shot[y:y + h, x:x + w].astype(float)
        assert region.shape == (h, w, 3), f"{name}: region {region.shape} off the screenshot"
        # A picture that did not load leaves the page's white with at most a small icon.
        inked = np.abs(region - 255.0).max(axis=2) > 24
        assert inked.mean() > 0.02 and region.std() > 8, f"{name}: blank on the screenshot"
        expected = np.asarray(Image.open(html.parent / m.group(1)).convert("RGB").resize((w, h), Image.BILINEAR),
                              float)
        diff = float(np.abs(region - expected).mean())
        assert diff < 12.0, f"{name}: the screenshot does not show its picture (mean difference {diff:.1f})"
        out[name] = diff
    return out
