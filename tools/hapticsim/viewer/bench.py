"""Benchmark of the viewer: where a frame's time goes, from a DDS sample to the page's render callback.

    python -m hapticsim.viewer.bench [--nodes 10000,100000] [--seconds 3]

For each mesh size a synthetic press is published on DDS at 60 Hz by a separate process (standing in for the
host; a random domain, loopback), with the publication's wall clock as the sample's sim time. The bridge takes
it and a headless chromium page renders it. The baseline, measured in the same run, sends the positions as
float32 (wire kind 3) instead of planar quantised u16 (kind 1).

Printed per size and encoding:
  - bridge / frame: the DDS take of a positions sample into the scene (deserialisation), and its encoding;
  - bytes / frame on the WebSocket;
  - page / frame: decoding into the position attribute, and the render call (which uploads it);
  - frames the page received per second, frames with new positions rendered per second, and the page's
    render callbacks per second;
  - the latency publication -> render callback, p50 and p99.
Before publishing, the page renders the same mesh standing still: its render callbacks per second are the cap
headless software GL (swiftshader) puts on this mesh whatever the viewer does ("static cap"); the live
rates are to be read against it.
"""
from __future__ import annotations

import random
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hapticsim import cliargs
from hapticsim.dds.topics import TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY

from .bridge import Bridge, BridgeThread, three_missing
from .dds_source import DdsSource
from .scene import Scene
from .synthetic import DdsPublisher, PressRun

CHROMIUM = Path("/usr/bin/chromium")


def publish(domain: int, nodes: int, seconds: float, wait_s: float) -> None:
    """The publisher process: the topology, then after `wait_s` positions at 60 Hz for `seconds`."""
    run = PressRun(side_nodes=int(round(np.sqrt(nodes))), press_s=seconds)
    pub = DdsPublisher(domain)
    pub.publish(TOPIC_MESH_TOPOLOGY, run.topology())
    frames = [run.positions(run.start_s + seconds * k / 30).ravel() for k in range(30)]
    print("ready", flush=True)
    time.sleep(wait_s)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        pub.publish(TOPIC_MESH_POSITIONS, {"object_id": 0, "revision": 0, "sim_time_ns": time.time_ns(),
                                           "xyz": frames[k % len(frames)]})
        k += 1
        time.sleep(max(0.0, t0 + k / 60.0 - time.monotonic()))
    print(f"published {k}", flush=True)
    time.sleep(0.5)


PERF = "({...hv.perf, renders: hv.renders, samples: hv.samples.length})"


def measure(browser: Any, nodes: int, quantise: bool, seconds: float) -> dict[str, float]:
    domain = random.randint(200, 229)
    static_s = 2.0
    scene = Scene()
    source = DdsSource(scene, domain).start()
    pub = subprocess.Popen([sys.executable, "-m", "hapticsim.viewer.bench", "--publish", str(domain),
                            "--nodes", str(nodes), "--seconds", str(seconds), "--wait", str(static_s + 8.0)],
                           stdout=subprocess.PIPE, text=True)
    try:
        assert pub.stdout is not None
        pub.stdout.readline()  # "ready": the topology is out, positions follow after the wait
        bridge = Bridge(scene=scene, fps=60.0, quantise=quantise)
        with BridgeThread(bridge) as bt:
            page = browser.new_page(viewport={"width": 640, "height": 400})
            t_ready = time.monotonic()
            page.goto(f"http://127.0.0.1:{bt.port}/")
            page.wait_for_function("hv.topologies > 0", timeout=30000)
            page.evaluate("hv.trackDisplacement = false")
            page.wait_for_timeout(500)
            r0 = page.evaluate("hv.renders")
            page.wait_for_timeout(static_s * 1e3)
            static_fps = (page.evaluate("hv.renders") - r0) / static_s
            # Wait for the publisher's first positions, then measure over its run.
            while time.monotonic() - t_ready < 60 and page.evaluate("hv.perf.decoded") == 0:
                page.wait_for_timeout(20)
            p0 = page.evaluate(PERF)
            a0, n0 = source.apply_s, source.applied
            e0, k0 = bridge.encode_s, bridge.encoded_frames
            t0 = time.monotonic()
            page.wait_for_timeout(seconds * 1e3)
            dt = time.monotonic() - t0
            p1 = page.evaluate(PERF)
            samples = page.evaluate(f"hv.samples.slice({p0['samples']})")
            a1, n1 = source.apply_s, source.applied
            e1, k1 = bridge.encode_s, bridge.encoded_frames
            page.close()
        out, _ = pub.communicate(timeout=seconds + 30)
    finally:
        if pub.poll() is None:
            pub.kill()
            pub.wait()
        source.stop()
    published = float(out.split()[-1]) if out.strip() else float("nan")
    lat = np.array([s["render"] - s["sim"] * 1e3 for s in samples]) if samples else np.array([np.nan])
    per = lambda ms, n: ms / max(1, n)  # noqa: E731
    return {"take_ms": per((a1 - a0) * 1e3, n1 - n0), "encode_ms": per((e1 - e0) * 1e3, k1 - k0),
            "bytes": float(64 + nodes * (6 if quantise else 12)),
            "decode_ms": per(p1["decodeMs"] - p0["decodeMs"], p1["decoded"] - p0["decoded"]),
            "render_ms": per(p1["renderMs"] - p0["renderMs"], p1["rendered"] - p0["rendered"]),
            "received": (p1["decoded"] - p0["decoded"]) / dt, "fps": (p1["samples"] - p0["samples"]) / dt, "callbacks": (p1["renders"] - p0["renders"]) / dt,
            "static": static_fps, "published_hz": published / seconds,
            "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99))}


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.viewer.bench", description=__doc__.split("\n\n")[0], epilog=__doc__)
    ap.add_argument("--nodes", default="10000,100000", help="comma-separated mesh sizes (nodes)")
    ap.add_argument("--seconds", type=cliargs.number(0.5, 600, unit="s"), default=3.0, help="publishing time per case")
    ap.add_argument("--publish", type=cliargs.number(0, 230, integer=True), default=None,
                    help="internal: be the publisher process on this domain")
    ap.add_argument("--wait", type=cliargs.number(0, 600, unit="s"), default=0.0, help="internal: see --publish")
    args = ap.parse_args(argv)
    try:
        sizes = [int(v) for v in args.nodes.split(",")]
        if not all(100 <= v <= 1_000_000 for v in sizes):
            raise ValueError
    except ValueError:
        print(f"hapticsim.viewer.bench: --nodes {args.nodes!r}: expected sizes in 100..1000000", file=sys.stderr)
        return 2
    if args.publish is not None:
        publish(args.publish, sizes[0], args.seconds, args.wait)
        return 0
    if three_missing() or not CHROMIUM.is_file():
        print(f"hapticsim.viewer.bench: {three_missing() or 'no /usr/bin/chromium (tools/setup)'}", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    print("| nodes | encoding | bridge: DDS take / frame | bridge: encode / frame | bytes / frame | "
          "page: decode / frame | page: render call / frame | frames received / s | new frames drawn / s | render callbacks / s | "
          "static cap / s | publish -> render p50 | p99 |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                    args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        for n in sizes:
            base: dict[str, float] | None = None
            for quantise in (False, True):
                r = measure(browser, n, quantise, args.seconds)
                name = "u16 planar" if quantise else "float32 (baseline)"
                ratio = "" if base is None else (
                    f" (x{r['bytes'] / base['bytes']:.2f} of baseline)")
                base = base or r
                print(f"| {n} | {name} | {r['take_ms']:.2f} ms | {r['encode_ms']:.2f} ms | "
                      f"{r['bytes'] / 1e3:.0f} kB{ratio} | {r['decode_ms']:.2f} ms | {r['render_ms']:.2f} ms | "
                      f"{r['received']:.1f} (of {r['published_hz']:.0f} published) | {r['fps']:.1f} | {r['callbacks']:.1f} | "
                      f"{r['static']:.1f} | {r['p50_ms']:.1f} ms | {r['p99_ms']:.1f} ms |", flush=True)
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
