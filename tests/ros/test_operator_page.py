"""The live operator page (``scripts/operator.py serve``) in a real browser: Debian's chromium,
headless, driven by Playwright, against the stack's separate processes in lockstep."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from walk_watch import WalkWatch

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
NODES = "--nodes=sim_bridge,state_estimator,planner,behavior,wbc_controller,operator"
# the flags this machine's notes give for a headless chromium on a closed network
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture
def page_server(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    proc = subprocess.Popen([sys.executable, "-u", str(ROOT / "scripts" / "operator.py"), "serve", "--port", "0"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url, lines, deadline = None, [], time.monotonic() + 30.0
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        line = proc.stdout.readline()
        lines.append(line)
        m = re.search(r"page at (http://\S+/)", line)
        url = m[1] if m else None
    assert url, f"the page server did not start: {''.join(lines)}"
    yield url
    proc.terminate()
    proc.wait(timeout=10)


@pytest.mark.slow
def test_the_page_shows_the_robot_and_a_click_walks_it_there(stack, probe, page_server, tmp_path, capsys):
    from playwright.sync_api import sync_playwright
    from thor_msgs.msg import FootstepPlan

    chromium = shutil.which("chromium")
    assert chromium, "Debian's chromium is missing: scripts/test.sh installs it (apt-get install chromium)"
    watch = WalkWatch(probe)
    plans = probe.collect("/planner/footsteps", FootstepPlan, "plans")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 760})
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_server)                          # open before the stack runs: it waits for data
        page.wait_for_function("window.__thor && window.__thor.timing.open", timeout=10000)
        run = stack(NODES)
        page.wait_for_function("window.__thor.timing.drawn", timeout=10000)
        timing = page.evaluate("window.__thor.timing")
        shown = timing["drawn_epoch_ms"] / 1000.0 - run.up_at   # every node up -> feet and DCM drawn
        with capsys.disabled():
            print(f"\n[page] feet and DCM drawn {shown:+.2f} s after the runner said every node is up (page opened "
                  f"before the stack: "
                  f"script {timing['script']:.0f} ms, socket open {timing['open']:.0f} ms after navigation)")
        watch.wait_standing()
        page.wait_for_function("document.getElementById('state').textContent === 'stand/double_support'",
                               timeout=10000)

        page.fill("#step", "1.2")
        u, v = page.evaluate("window.__thor.toCanvas(0.5, 0.0)")
        box = page.locator("#floor").bounding_box()
        page.mouse.click(box["x"] + u, box["y"] + v)
        page.wait_for_function("document.getElementById('answer').textContent.includes('walk_to')", timeout=5000)
        assert probe.spin_until(lambda: watch.state.startswith("walk/"), 30.0), f"no walk: {watch.state}"
        probe.spin_until(lambda: any(m.step_index >= 2 for m in watch.status), 120.0)
        shot = tmp_path / "operator_page.png"
        page.screenshot(path=str(shot))
        if os.environ.get("THOR_SCREENSHOT_DIR"):
            shutil.copy(shot, Path(os.environ["THOR_SCREENSHOT_DIR"]) / shot.name)
        page.wait_for_function("document.getElementById('feedback').textContent.startsWith('reached')",
                               timeout=300000)
        feedback = page.inner_text("#feedback")
        browser.close()
    goal = plans[-1].goal.position
    with capsys.disabled():
        print(f"[page] click -> goal ({goal.x:.3f}, {goal.y:.3f}); {feedback}; console errors {errors}; "
              f"screenshot {shot}")
    assert not errors, errors
    assert shown <= 2.0, f"{shown:.2f} s after the stack was up to show the robot"
    assert abs(goal.x - 0.5) < 0.02 and abs(goal.y) < 0.02, (goal.x, goal.y)
    assert shot.stat().st_size > 10000
