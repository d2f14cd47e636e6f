"""``gafd-cad serve`` driven through its pages in Debian's headless Chromium (selenium with
Debian's chromedriver; no browser download): the ball and the lamp cap (internal grasp) designed
through the upload page, the 3D view loaded and drawn, a finger's STEP downloaded by the browser
and re-imported as one valid solid, a bad upload's message on the page.  The screenshots go to
``$GAFD_SCREENSHOTS`` (else the test's temporary folder)."""

from __future__ import annotations

import io
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PARTS
from servekit import Server

from gafd_cad.occ import step, topo

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
selenium = pytest.importorskip("selenium", reason="selenium is in the test extra")
pytestmark = [pytest.mark.xdist_group("serve"),
              pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="needs Debian's chromium and chromium-driver")]


@pytest.fixture
def browser(tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    o = webdriver.ChromeOptions()
    o.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=1280,2400",
              f"--user-data-dir={tmp_path / 'chromium-profile'}"):
        o.add_argument(a)
    d = webdriver.Chrome(service=Service(DRIVER), options=o)
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    d.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
    d.downloads = downloads
    try:
        yield d
    finally:
        d.quit()


def _shots(tmp_path) -> Path:
    p = Path(os.environ.get("GAFD_SCREENSHOTS") or tmp_path / "shots")
    p.mkdir(parents=True, exist_ok=True)
    return p


def _until(check, timeout_s: float, what: str, poll: float = 0.5):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = check()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"{what}: not within {timeout_s} s")


def _start(d, srv, part: Path, grasp: str, shots: Path | None = None) -> str:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    d.get(srv.url + "/")
    _until(lambda: len(Select(d.find_element(By.ID, "gripper")).options) > 3, 30, "the gripper list")
    d.find_element(By.ID, "part").send_keys(str(part))
    Select(d.find_element(By.ID, "grasp")).select_by_value(grasp)
    rest = Select(d.find_element(By.ID, "rest"))  # how the part lies, and the fixture: the file's pose, free, unless chosen
    assert [o.get_attribute("value") for o in rest.options] == ["model", "stable", "stable:2", "stable:3"]
    assert rest.first_selected_option.get_attribute("value") == "model"
    assert not d.find_element(By.ID, "fixture").is_selected()
    trials = d.find_element(By.ID, "trials")
    trials.clear()
    trials.send_keys("2")
    if shots:
        d.save_screenshot(str(shots / "serve_upload.png"))
    d.find_element(By.ID, "start").click()
    _until(lambda: "/jobs/" in d.current_url, 120, "the job page")
    return d.current_url.rsplit("/", 1)[1]


#: what the three.js scene holds, counted in the page
SCENE = """const v = window.gafdView; if (!v || !v.loaded) return null;
let meshes = 0; v.scene.traverse((o) => { if (o.isMesh) meshes += 1; });
return {meshes: meshes, triangles: v.triangles, error: v.error};"""


def _view_pixels(d) -> dict:
    """What the WebGL canvas shows: counts of the part's orange and the fingers' blue and green."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    img = np.asarray(Image.open(io.BytesIO(d.find_element(By.CSS_SELECTOR, "#view canvas").screenshot_as_png))
                     .convert("RGB")).reshape(-1, 3).astype(int)
    r, g, b = img.T
    orange = int(np.sum((r > 180) & (g > 110) & (g < 230) & (b < 140) & (r - b > 80)))
    blue = int(np.sum((b > 120) & (b - r > 50) & (b > g)))
    green = int(np.sum((g > 110) & (g - r > 40) & (g >= b)))
    return {"orange": orange, "blue": blue, "green": green, "pixels": len(img)}


def test_the_page_designs_the_ball_and_the_cap_and_the_browser_downloads_valid_fingers(tmp_path, browser):
    from selenium.webdriver.common.by import By

    d, shots = browser, _shots(tmp_path)
    srv = Server(tmp_path / "data", "--jobs", "2")
    try:
        ids = {"ball": _start(d, srv, PARTS / "ping_pong_ball.step", "auto", shots)}
        _until(lambda: d.find_element(By.ID, "state").text.startswith("running"), 60, "the ball's job running")
        _until(lambda: d.find_element(By.ID, "bar-box").is_displayed(), 120, "a progress bar on the page")
        stage = d.find_element(By.ID, "stage").text
        assert stage and "/jobs/" not in stage and str(tmp_path) not in stage, stage
        d.save_screenshot(str(shots / "serve_progress.png"))
        ids["cap"] = _start(d, srv, PARTS / "emergency_lamp_cap.step", "internal")
        for name, job_id in ids.items():
            d.get(f"{srv.url}/jobs/{job_id}")
            _until(lambda: d.find_element(By.ID, "state").text in ("done", "failed", "cancelled"), 900, f"{name} finished")
            assert d.find_element(By.ID, "state").text == "done", d.find_element(By.ID, "message").text
            view = _until(lambda: d.execute_script(SCENE), 60, f"{name}: the 3D view loaded")
            assert view["error"] == "" and view["meshes"] == 6 and view["triangles"] > 500, view
            time.sleep(0.5)
            px = _view_pixels(d)
            assert px["orange"] > 0.005 * px["pixels"], px  # the part is drawn
            assert px["blue"] > 200 and px["green"] > 200, px  # and both fingers
            summary = d.find_element(By.ID, "summary").text
            assert "clash check clear" in summary and "verification" in summary, summary
            assert len(d.find_elements(By.CSS_SELECTOR, "#ranking tr")) >= 2
            if name == "ball":
                d.save_screenshot(str(shots / "serve_result.png"))
            link = d.find_element(By.CSS_SELECTOR, 'a[data-file="finger_1.step"]')
            expected = f"{'ping_pong_ball' if name == 'ball' else 'emergency_lamp_cap'}_finger_1.step"
            link.click()
            got = _until(lambda: (d.downloads / expected).is_file() and not list(d.downloads.glob("*.crdownload"))
                         and d.downloads / expected, 60, f"{name}: the download")
            solids = topo.subshapes(step.read_step(got).shape, "solid")
            assert len(solids) == 1 and topo.is_valid(solids[0]) and topo.volume_props(solids[0])[0] > 100
            assert "finger_1" in d.find_element(By.ID, "summary").text
        # a bad upload shows the command line's message on the page, and starts nothing
        bad = tmp_path / "notes.step"
        bad.write_text("these are not the parts you are looking for\n")
        d.get(srv.url + "/")
        d.find_element(By.ID, "part").send_keys(str(bad))
        d.find_element(By.ID, "start").click()
        msg = _until(lambda: d.find_element(By.ID, "error").text, 60, "the error on the page")
        assert msg.startswith("part file notes.step is not a STEP file") and "/jobs/" not in d.current_url, msg
        d.save_screenshot(str(shots / "serve_bad_upload.png"))
        assert len(srv.json("/api/jobs")[1]["jobs"]) == 2
    finally:
        srv.stop()
