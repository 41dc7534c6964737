"""The viewer in a real browser: Debian's chromium, headless, driven by Playwright.

A synthetic press published on DDS (a stand-in for the host) reaches the page through the bridge; a recording
replays and seeks to an event; the virtual instrument drives the emulator's hand; screenshots are compared with
the ones committed under tools/hapticsim/viewer/docs/ (HAPTICSIM_UPDATE_SCREENSHOTS=1 rewrites them).
"""
from __future__ import annotations

import contextlib
import os
import random
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hapticsim.viewer.bridge import Bridge, BridgeThread, HandLink, Workspace, three_missing
from hapticsim.viewer.synthetic import PressRun, write_recording

CHROMIUM = Path("/usr/bin/chromium")
DOCS = Path(__file__).resolve().parents[1] / "hapticsim" / "viewer" / "docs"
VIEWPORT = {"width": 960, "height": 600}

if not CHROMIUM.is_file():
    pytest.skip("Debian's chromium is not installed (tools/apt-packages.txt; run tools/setup)", allow_module_level=True)
if three_missing():
    pytest.skip(str(three_missing()), allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (tools/requirements.txt)")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                              args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu-sandbox"])
        yield b
        b.close()


class Page:
    """A page with its console errors collected."""

    def __init__(self, browser: Any, url: str) -> None:
        self.errors: list[str] = []
        self.page = browser.new_page(viewport=VIEWPORT)
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)

    def js(self, expr: str) -> Any:
        return self.page.evaluate(expr)

    def wait(self, expr: str, timeout: float = 15.0) -> Any:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            v = self.js(expr)
            if v:
                return v
            self.page.wait_for_timeout(50)
        raise AssertionError(f"page: {expr} stayed false")

    def close(self) -> None:
        self.page.close()


def compare_screenshot(png: bytes, name: str) -> None:
    from io import BytesIO

    from PIL import Image

    ref = DOCS / name
    if os.environ.get("HAPTICSIM_UPDATE_SCREENSHOTS") or not ref.is_file():
        DOCS.mkdir(parents=True, exist_ok=True)
        ref.write_bytes(png)
        if not os.environ.get("HAPTICSIM_UPDATE_SCREENSHOTS"):
            pytest.fail(f"no reference screenshot {ref}: written now, commit it")
    a = np.asarray(Image.open(BytesIO(png)).convert("RGB"), dtype=np.int16)
    b = np.asarray(Image.open(ref).convert("RGB"), dtype=np.int16)
    assert a.shape == b.shape, (a.shape, b.shape)
    diff = np.abs(a - b).max(axis=2)
    # Software GL and font hinting differ a little between machines; a wrong scene differs a lot.
    assert float((diff > 48).mean()) < 0.03 and float(diff.mean()) < 6.0, (float((diff > 48).mean()), diff.mean())


def test_live_press_moves_the_mesh_and_the_force_bar(browser: Any) -> None:
    from hapticsim.dds.topics import TOPIC_MESH_TOPOLOGY
    from hapticsim.viewer.dds_source import DdsSource
    from hapticsim.viewer.scene import Scene
    from hapticsim.viewer.synthetic import DdsPublisher

    domain = random.randint(200, 229)
    run = PressRun(side_nodes=31, press_s=1.2)
    pub = DdsPublisher(domain)
    pub.publish(TOPIC_MESH_TOPOLOGY, run.topology())
    scene = Scene()
    source = DdsSource(scene, domain).start()
    page = None
    try:
        with BridgeThread(Bridge(scene=scene, fps=60.0)) as bt:
            page = Page(browser, f"http://127.0.0.1:{bt.port}/")
            page.wait("hv.connected && hv.topologies > 0")
            # A drawn frame of the mesh at rest before the press, however slowly a loaded machine renders.
            for topic, s in run.samples(0.0):
                pub.publish(topic, s)
            page.wait("hv.dispHistory.length > 0 && hv.barHistory.length > 0")
            t0 = time.monotonic()
            events = run.events()
            peak_t = run.start_s + 0.5 * run.press_s
            held = False
            while (t := time.monotonic() - t0) < run.start_s + run.press_s + 0.4:
                if not held and t >= peak_t:
                    # Held at the deepest point until the page has drawn it, however slowly it renders here.
                    deadline = time.monotonic() + 20.0
                    while time.monotonic() < deadline and not page.js(
                            "hv.dispHistory.length > 0 && Math.max(...hv.dispHistory) > 0.004 && "
                            "Math.max(...hv.barHistory) > 1.5"):
                        for topic, s in run.samples(peak_t):
                            pub.publish(topic, s)
                        time.sleep(1 / 30)
                    t0 = time.monotonic() - peak_t
                    held = True
                    continue
                for topic, s in run.samples(t):
                    pub.publish(topic, s)
                while events and events[0][0] <= t:
                    _, topic, s = events.pop(0)
                    pub.publish(topic, s)
                time.sleep(1 / 60)
            page.wait("hv.dispHistory.length > 0 && hv.dispHistory[hv.dispHistory.length - 1] < 5e-4")
            disp = page.js("hv.dispHistory")
            bars = page.js("hv.barHistory")
            assert page.js("hv.frames") >= 3  # at rest, at the deepest, after: as many more as it draws
            peak = int(np.argmax(disp))
            assert disp[peak] > 0.004 and min(disp[:peak + 1]) < 5e-4 and disp[-1] < 5e-4
            bpeak = int(np.argmax(bars))
            assert bars[bpeak] > 1.5 and min(bars[:bpeak + 1]) < 0.1 and bars[-1] < 0.1
            assert page.wait("hv.events.length >= 3")
            assert {e["kind"] for e in page.js("hv.events")} >= {"CONTACT_START", "CUT_START", "CONTACT_LOST"}
            assert page.js("hv.latencies.length") >= 3  # one per drawn frame: few on a loaded machine
            assert page.errors == []
    finally:
        if page is not None:
            page.close()
        source.stop()


def test_replay_seeks_to_an_event_and_matches_the_screenshot(browser: Any, tmp_path: Path) -> None:
    from hapticsim.viewer.replay import Recording

    rec = tmp_path / "run.jsonl"
    run = PressRun(side_nodes=31, second_tool=True)
    write_recording(rec, run, 2.0)
    with BridgeThread(Bridge(recording=Recording(rec), fps=60.0)) as bt:
        page = Page(browser, f"http://127.0.0.1:{bt.port}/")
        try:
            page.wait("hv.mode === 'replay' && hv.topologies > 0 && hv.marks.length === 3")
            page.js("hv.pause()")
            cut = [m for m in page.js("hv.marks") if m["topic"] == "cut"][0]
            page.page.click(".mark.cut")  # the event mark on the timeline seeks there
            page.wait(f"hv.replay && !hv.replay.playing && Math.abs(hv.replay.t - {cut['t']}) < 1e-6")
            page.wait("hv.lastState && hv.lastState.forces.length && hv.lastState.forces[0].bar > 2")
            page.wait("hv.maxDisplacement() > 0.005")
            # The board's patch as recorded (its faces and ring as the host downloaded them, not rebuilt from
            # the topology), the contact face under tool 0, and both tools with a force bar each.
            page.wait("hv.patchShown !== null")
            assert page.js("hv.patchShown") == {"tool": 0, "patch_id": 1, "faces": len(run.patch_faces),
                                                "nodes": len(run.patch_nodes), "ring": len(run.ring_nodes)}
            assert page.js("hv.overlays()") == [{"id": 0, "patch": 3 * len(run.patch_faces), "face": 3,
                                                 "ring": len(run.ring_nodes)}]
            assert page.js("hv.toolIds()") == [0, 1]
            assert page.js("document.querySelectorAll('#bars .bar').length") == 2
            page.page.wait_for_timeout(300)
            assert page.errors == []
            compare_screenshot(page.page.screenshot(), "replay.png")
        finally:
            page.close()


@contextlib.contextmanager
def driving_page(browser: Any, tmp_path: Path, hand: HandLink) -> Iterator[Page]:
    """A page that drives `hand` (the token granted) over a short replay, closed afterwards."""
    from hapticsim.viewer.replay import Recording

    rec = tmp_path / "run.jsonl"
    write_recording(rec, PressRun(side_nodes=11), 0.5)
    with BridgeThread(Bridge(recording=Recording(rec), token="tok", hand=hand, fps=60.0)) as bt:
        page = Page(browser, f"http://127.0.0.1:{bt.port}/#token=tok")
        try:
            page.wait("hv.connected && hv.mode === 'replay'")
            page.page.click("#drive")
            page.wait("hv.driving")
            yield page
        finally:
            page.close()


def test_the_virtual_instrument_moves_the_emulated_tool_into_contact(browser: Any, tmp_path: Path) -> None:
    log = tmp_path / "emulator.csv"
    emu = subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", "virtual://viewer-test",
                            "--self-host", "--scenario", "press", "--contact-point=0,0,0", "--live-hand", "0",
                            "--live-wait", "--duration", "30", "--no-status", "--log", str(log)],
                           stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert emu.stderr is not None
        line = emu.stderr.readline()
        assert "live hand targets on udp 127.0.0.1:" in line, line
        port = int(line.rsplit(":", 1)[1])
        with driving_page(browser, tmp_path, HandLink(port, Workspace((0.0, 0.0, 0.01), 0.05))) as page:
            page.page.keyboard.press("p")  # press: 3 mm into the surface
            page.page.wait_for_timeout(600)
            m = page.page.mouse
            m.move(480, 300)
            m.down()
            for k in range(1, 41):
                m.move(480 + 3 * k, 300)  # 12 cm of screen at 0.1 mm per pixel: 12 mm to the right
                page.page.wait_for_timeout(20)
            m.up()
            page.page.wait_for_timeout(800)
            assert page.errors == []
    finally:
        emu.terminate()
        emu.wait(10)
    rows = np.genfromtxt(log, delimiter=",", names=True)
    assert rows.size > 100
    moved = rows["pos_x"].max() - rows["pos_x"][0]
    assert moved > 0.005, moved
    assert rows["in_contact"].max() == 1
    assert rows["pos_z"].min() < 0.0  # pressed into the patch the host stub put under the point


def test_the_jaws_close_and_open_continuously_from_the_page(browser: Any, tmp_path: Path) -> None:
    """Held G closes the grasper's jaws gradually, held F opens them, Shift + wheel steps them: the bridge
    sends the emulator's live hand a jaw (closing fraction) that passes through values between open and
    closed, monotonically and within 0..1."""
    import json
    import socket

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.05)
    ws = Workspace((0.0, 0.0, 0.01), 0.05, max_jaw_rate=4.0)
    hand = HandLink(int(rx.getsockname()[1]), ws)

    def jaws() -> list[float]:
        out = []
        while True:
            try:
                out.append(float(json.loads(rx.recv(4096))["jaw"]))
            except (TimeoutError, socket.timeout):
                return out

    try:
        with driving_page(browser, tmp_path, hand) as page:
            jaws()
            kb = page.page.keyboard
            kb.down("g")
            page.wait("hv.target.jaw >= 1", timeout=20.0)
            kb.up("g")
            page.page.wait_for_timeout(300)
            closing = jaws()
            kb.down("f")
            page.wait("hv.target.jaw <= 0", timeout=20.0)
            kb.up("f")
            page.page.wait_for_timeout(300)
            opening = jaws()
            page.page.mouse.move(480, 300)
            kb.down("Shift")
            for _ in range(3):
                page.page.mouse.wheel(0, -100)  # up: close by a tenth a notch
                page.page.wait_for_timeout(100)
            kb.up("Shift")
            page.wait("Math.abs(hv.target.jaw - 0.3) < 1e-6")
            assert "jaw 30 % closed" in page.js("document.getElementById('jaw').textContent")
            assert page.errors == []
    finally:
        rx.close()
    assert closing[-1] == pytest.approx(1.0) and opening[-1] == pytest.approx(0.0)
    between = [j for j in closing if 0.05 < j < 0.95]
    assert len(set(between)) >= 3, closing  # continuous, not a button
    assert closing == sorted(closing) and opening == sorted(opening, reverse=True)
    assert all(0.0 <= j <= 1.0 for j in closing + opening)
