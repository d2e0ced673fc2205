"""gantry-cosim animate and report.html: a paper case and a control case animated (the frames
counted, the motion visible between frames), the run's and a study's report opened in headless
Chromium where it is installed (every image loaded, the recommendation visible), else parsed
with every embedded image decoded."""
import base64
import io
import math
import os
import shutil
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cosim_master import read_csv
from gantry_cosim.cli import main
from gantry_cosim.options import SCENARIOS

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture(scope="module")
def runs(fmus, tmp_path_factory):
    """The paper's 12 m case (with its rigid variant) and the feedback-controlled case, 20 s each."""
    root = tmp_path_factory.mktemp("runs")
    folders = {}
    for name, scenario in (("paper", SCENARIOS / "paper" / "bang-bang-12m.toml"),
                           ("control", SCENARIOS / "control" / "feedback.toml")):
        folders[name] = root / name
        assert main(["run", str(scenario), "--out", str(folders[name]), "--quiet"]) == 0
    return folders


def _frames(path):
    with Image.open(path) as gif:
        frames = []
        for i in range(gif.n_frames):
            gif.seek(i)
            frames.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
        return frames, gif.info.get("duration")


@pytest.mark.parametrize("case, fps, speed", [("paper", 10, 1.0), ("control", 5, 2.0)])
def test_the_animation_has_a_frame_per_step_of_film_and_the_crane_moves(runs, case, fps, speed, capsys):
    """A run of T s at ``speed`` simulated s per film s and ``fps``: ⌈T fps / speed⌉ frames and
    the last row; consecutive frames differ (the payload swings, the cursor runs), and the
    scene changes between the start and the middle of the run."""
    out = runs[case] / f"film-{case}.gif"
    assert main(["animate", str(runs[case]), "--out", str(out), "--fps", str(fps), "--speed", str(speed)]) == 0
    frames, duration = _frames(out)
    end = float(read_csv(runs[case] / "results.csv")["time"][-1])
    assert len(frames) == math.ceil(end * fps / speed - 1e-9) + 1
    assert duration == round(1000 / fps)
    changed = [np.mean(np.any(a != b, axis=2)) for a, b in zip(frames, frames[1:])]
    assert min(changed) > 0, "a frame repeats the one before"
    scene = slice(None), slice(0, frames[0].shape[1] * 6 // 10)        # the crane's half of the picture
    assert np.mean(np.any(frames[0][scene] != frames[len(frames) // 2][scene], axis=2)) > 1e-3
    assert f"{len(frames)} frames -> {out}" in capsys.readouterr().out


def test_a_folder_that_is_not_a_crane_run_is_refused_with_the_reason(fmus, tmp_path, capsys):
    folder = tmp_path / "two-mass"
    assert main(["run", str(SCENARIOS / "two-mass.toml"), "--out", str(folder), "--quiet", "--no-plots"]) == 0
    assert main(["animate", str(folder)]) == 2
    assert "only crane runs" in capsys.readouterr().err
    assert main(["animate", str(tmp_path / "nothing")]) == 2


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.classes, self.text = [], {}, []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        self._class = attrs.get("class")

    def handle_data(self, data):
        if getattr(self, "_class", None):
            self.classes.setdefault(self._class, []).append(data)
        self.text.append(data)


def _parsed(path):
    page = _Page()
    page.feed(Path(path).read_text(encoding="utf-8"))
    for src in page.images:
        assert src.startswith("data:image/"), src[:40]
        with Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as picture:
            picture.load()
            assert picture.size[0] > 100
    return page


def _in_browser(path):
    """(every image's naturalWidth, the recommendation's visible text) in headless Chromium, whose
    profile and singleton folders go to a temporary folder removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="chromium-") as folder:
        return _in_chromium(path, folder)


def _in_chromium(path, folder):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    options = Options()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"):
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={folder}/profile")
    driver = webdriver.Chrome(service=Service(DRIVER, env={**os.environ, "TMPDIR": folder}), options=options)
    try:
        driver.get(Path(path).resolve().as_uri())
        widths = driver.execute_script("return Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)")
        found = driver.find_elements(By.CSS_SELECTOR, ".recommendation")
        shown = found[0].text if found and found[0].is_displayed() else None
        return widths, shown
    finally:
        driver.quit()


def _browser_available():
    if not (CHROMIUM and DRIVER):
        return False
    try:
        import selenium  # noqa: F401
    except ImportError:
        return False
    return True


def test_the_run_report_says_what_ran_and_embeds_every_figure_and_the_animation(runs, capsys):
    folder = runs["paper"]
    assert main(["animate", str(folder)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"report: {folder / 'report.html'}"
    page = _parsed(folder / "report.html")
    text = " ".join(page.text)
    for fact in ("bang-bang-12m", "gauss-seidel", "FlexibleFrame", "TrolleyPayload", "gantry-cosim (native C)",
                 "completed", "peak_theta", "end buffer"):
        assert fact in text, fact
    pictures = sorted(folder.glob("*.png")) + [folder / "animation.gif"]
    assert len(page.images) == len(pictures) >= 5
    if _browser_available():
        widths, _ = _in_browser(folder / "report.html")
        assert len(widths) == len(pictures) and min(widths) > 100, widths


def test_a_study_report_puts_its_recommendation_first(fmus, tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["validate-steps", str(SCENARIOS / "paper" / "msd-pendulum.toml"), "--steps", "0.01,0.005,0.0025",
                 "--algorithms", "gauss-seidel", "--stop", "2", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"report: {out / 'report.html'}"
    page = _parsed(out / "report.html")
    recommendation = " ".join(page.classes["recommendation"])
    assert recommendation.startswith("Recommended: gauss-seidel") or recommendation.startswith("No scheme")
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.index("recommendation") < html.index("<table")          # first, then the tables
    assert len(page.images) == 1
    if _browser_available():
        widths, shown = _in_browser(out / "report.html")
        assert widths and min(widths) > 100 and shown == recommendation.strip()
