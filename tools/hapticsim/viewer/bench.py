"""Benchmark of the viewer: the bridge's cost per frame and the latency DDS sample -> page render callback.

    python -m hapticsim.viewer.bench [--nodes 10000,100000] [--seconds 3]

For each mesh size a synthetic press is published on DDS at 60 Hz (on a random domain, loopback), with the
publication's wall clock as the sample's sim time; the bridge takes it and a headless chromium page renders it.
The baseline, measured in the same run, sends the positions as float32 (wire kind 3) instead of quantised u16.
Printed: a table per size and encoding with the bridge's encode cost per frame, the bytes per frame, the frames
the page received per second and the latency publication -> render callback (p50, p99).
"""
from __future__ import annotations

import random
import sys
import time
from pathlib import Path

import numpy as np

from hapticsim import cliargs
from hapticsim.dds.topics import TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY

from .bridge import Bridge, BridgeThread, three_missing
from .dds_source import DdsSource
from .scene import Scene
from .synthetic import DdsPublisher, PressRun

CHROMIUM = Path("/usr/bin/chromium")


def measure(browser: object, nodes: int, quantise: bool, seconds: float) -> dict[str, float]:
    domain = random.randint(200, 229)
    side = int(round(np.sqrt(nodes)))
    run = PressRun(side_nodes=side, press_s=seconds)
    pub = DdsPublisher(domain)
    pub.publish(TOPIC_MESH_TOPOLOGY, run.topology())
    scene = Scene()
    source = DdsSource(scene, domain).start()
    frames = [run.positions(run.start_s + seconds * k / 30).ravel().tolist() for k in range(30)]
    bridge = Bridge(scene=scene, fps=60.0, quantise=quantise)
    with BridgeThread(bridge) as bt:
        page = browser.new_page(viewport={"width": 640, "height": 400})  # type: ignore[attr-defined]
        page.goto(f"http://127.0.0.1:{bt.port}/")
        page.wait_for_function("hv.topologies > 0", timeout=30000)
        page.evaluate("hv.trackDisplacement = false")
        n0 = page.evaluate("hv.samples.length")
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < seconds:
            pub.publish(TOPIC_MESH_POSITIONS, {"object_id": 0, "revision": 0, "sim_time_ns": time.time_ns(),
                                               "xyz": frames[k % len(frames)]})
            k += 1
            time.sleep(max(0.0, t0 + k / 60.0 - time.monotonic()))
        page.wait_for_timeout(300)
        samples = page.evaluate("hv.samples")[n0:]
        page.close()
        enc = bridge.encode_s / max(1, bridge.encoded_frames)
    source.stop()
    lat = np.array([s["render"] - s["sim"] * 1e3 for s in samples]) if samples else np.array([np.nan])
    size = 64 + nodes * (6 if quantise else 12)
    return {"encode_ms": enc * 1e3, "bytes": float(size), "fps": len(samples) / seconds,
            "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)), "published": float(k)}


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.viewer.bench", description=__doc__.split("\n\n")[0], epilog=__doc__)
    ap.add_argument("--nodes", default="10000,100000", help="comma-separated mesh sizes (nodes)")
    ap.add_argument("--seconds", type=cliargs.number(0.5, 600, unit="s"), default=3.0, help="publishing time per case")
    args = ap.parse_args(argv)
    try:
        sizes = [int(v) for v in args.nodes.split(",")]
        if not all(100 <= v <= 1_000_000 for v in sizes):
            raise ValueError
    except ValueError:
        print(f"hapticsim.viewer.bench: --nodes {args.nodes!r}: expected sizes in 100..1000000", file=sys.stderr)
        return 2
    if three_missing() or not CHROMIUM.is_file():
        print(f"hapticsim.viewer.bench: {three_missing() or 'no /usr/bin/chromium (tools/setup)'}", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    print("| nodes | encoding | bridge encode / frame | bytes / frame | frames rendered / s | "
          "DDS publish -> render p50 | p99 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                    args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        for n in sizes:
            for quantise in (False, True):
                r = measure(browser, n, quantise, args.seconds)
                name = "u16 quantised" if quantise else "float32 (baseline)"
                print(f"| {n} | {name} | {r['encode_ms']:.2f} ms | {r['bytes'] / 1e3:.0f} kB | {r['fps']:.1f} "
                      f"(of {r['published'] / args.seconds:.0f} published) | {r['p50_ms']:.1f} ms | "
                      f"{r['p99_ms']:.1f} ms |", flush=True)
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
