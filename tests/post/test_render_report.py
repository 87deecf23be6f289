"""``multisph report``: a self-contained HTML page, shown in headless Chromium when present."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from multisph import cli

_EXTERNAL = re.compile(r"(https?:|ftp:|//[a-z0-9])", re.IGNORECASE)


def _check_self_contained(page: str) -> list[str]:
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    text = re.sub(r'"data:[^"]*"', '""', page)  # base64 may hold "//"
    assert not _EXTERNAL.search(text), _EXTERNAL.search(text)
    assert "<link" not in text and "<script" not in text and "url(" not in text
    assert "href=" not in text and "<iframe" not in text
    sources = re.findall(r'src="([^"]*)"', page)
    assert sources and all(s.startswith("data:") for s in sources)
    for src in sources:  # every inlined image decodes to a PNG
        mime, data = src[5:].split(";base64,")
        raw = base64.b64decode(data)
        if mime == "image/png":
            assert raw.startswith(b"\x89PNG")
    return sources


def test_report_2d(run_2d: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "report.html"
    assert cli.main(["report", str(run_2d), "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    page = out.read_text(encoding="utf-8")
    sources = _check_self_contained(page)
    assert len(sources) == 2 + 4  # the last frame, the statistics, a strip of 4 frames
    for text in ("tiny 2d", "Statistics", "water, oil", "&quot;particle_radius&quot;: 0.02"):
        assert text in page
    # the statistics that stay 0 (no phase change, no unconverged solve) in one line
    zero_line = re.search(r'id="zero-series">0 in every frame: ([^<]*)<', page)
    assert zero_line and "phase_switches" in zero_line.group(1)


def test_the_reports_strip_shares_one_colour_scale(run_2d: Path, monkeypatch) -> None:
    """The strip's frames are drawn on the range and view of all of them, as render draws a
    run: frame_image gets the strip's frames for its scale."""
    from multisph.post import render, report

    scales = []
    original = render.frame_image

    def recording(run, frame, field_name, **options):
        scales.append([f.index for f in options.get("scale_frames") or [frame]])
        return original(run, frame, field_name, **options)

    monkeypatch.setattr(report, "frame_image", recording)
    report.write_report(run_2d, run_2d / "scale.html")
    strip = scales[-4:]
    assert len({tuple(s) for s in strip}) == 1 and len(strip[0]) == 4


def test_report_3d_with_movie(run_3d: Path, tmp_path: Path) -> None:
    assert cli.main(["render", str(run_3d), "--backend", "matplotlib", "--every", "5"]) == 0
    assert cli.main(["report", str(run_3d)]) == 0
    page = (run_3d / "report.html").read_text(encoding="utf-8")
    sources = _check_self_contained(page)
    assert any(s.startswith("data:video/mp4;base64,") for s in sources)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_report_shows_in_headless_chromium(run_2d: Path, tmp_path: Path) -> None:
    out = tmp_path / "report.html"
    assert cli.main(["report", str(run_2d), "--out", str(out)]) == 0
    shot = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            ["chromium", "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--no-first-run", f"--user-data-dir={profile}", f"--screenshot={shot}",
             "--window-size=1200,900", out.resolve().as_uri()],
            check=True, capture_output=True, timeout=120)
    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (900, 1200)
    assert float(img.std()) > 0.05
    # The plots' line colour (matplotlib's C0) is on screen: the statistics were drawn.
    c0 = np.all(np.abs(img * 255 - np.array([0x1F, 0x77, 0xB4])) < 8, axis=-1)
    assert c0.sum() > 300
