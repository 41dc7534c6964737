"""Live viewer of the simulator over DDS: the mesh deforming, the tool, and a force bar chart ([0027]).

    python -m hapticsim.dds.viewer [--domain N] [--seconds S] [--fps F] [--out DIR] [--window]

With a display and --window it opens a window; otherwise (headless) it writes PNG frames to DIR and an
animation (animation.gif) built from them.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from hapticsim import cliargs
from hapticsim.dds.listen import open_participant, reader_qos
from hapticsim.dds.render import FrameState, draw, new_figure
from hapticsim.dds.topics import (TOPIC_FORCE, TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY, TOPIC_TOOL_STATE,
                                  TOPICS)


def apply_sample(st: FrameState, topic: str, s: Any) -> None:
    """Folds one received sample into the frame state."""
    if topic == TOPIC_MESH_TOPOLOGY:
        st.triangles[s.object_id] = np.asarray(s.triangles, dtype=np.int64).reshape(-1, 3)
    elif topic == TOPIC_MESH_POSITIONS:
        st.set_positions(s.object_id, np.asarray(s.xyz))
        st.sim_time_s = s.sim_time_ns * 1e-9
    elif topic == TOPIC_TOOL_STATE:
        st.tool_point[s.tool_id] = np.array([s.point.x, s.point.y, s.point.z])
        st.tool_axis[s.tool_id] = np.array([s.axis.x, s.axis.y, s.axis.z])
    elif topic == TOPIC_FORCE:
        st.force[s.tool_id] = np.array([s.force.x, s.force.y, s.force.z])
        st.normal[s.tool_id] = float(s.normal)


def run(domain_id: int, seconds: float, fps: float, out_dir: Path | None, window: bool,
        max_frames: int = 300) -> list[Path]:
    participant = open_participant(domain_id)
    wanted = (TOPIC_MESH_TOPOLOGY, TOPIC_MESH_POSITIONS, TOPIC_TOOL_STATE, TOPIC_FORCE)
    readers = {n: DataReader(participant, Topic(participant, n, TOPICS[n][0]), qos=reader_qos(TOPICS[n][1]))
               for n in wanted}
    st = FrameState()
    fig, ax3d, axbar = new_figure()
    if window:
        import matplotlib.pyplot as plt

        plt.ion()
        plt.show(block=False)
    frames: list[Path] = []
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    next_frame = start
    while time.monotonic() - start < seconds and len(frames) < max_frames:
        for name, reader in readers.items():
            for sample in reader.take(N=256):
                apply_sample(st, name, sample)
        now = time.monotonic()
        if now >= next_frame and st.positions:
            next_frame = now + 1.0 / fps
            draw(fig, ax3d, axbar, st)
            if window:
                fig.canvas.draw_idle()
                fig.canvas.flush_events()
            if out_dir is not None:
                path = out_dir / f"frame_{len(frames):04d}.png"
                fig.savefig(path, dpi=80)
                frames.append(path)
                print(f"\r[viewer] {len(frames)} frames, t_sim = {st.sim_time_s:.3f} s", end="", flush=True)
        time.sleep(0.002)
    if frames:
        print()
        write_animation(frames, out_dir / "animation.gif" if out_dir else None, fps)
    return frames


def write_animation(frames: list[Path], target: Path | None, fps: float) -> None:
    if target is None or not frames:
        return
    from PIL import Image

    images = [Image.open(p) for p in frames]
    images[0].save(target, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    print(f"[viewer] wrote {target}")


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.dds.viewer", description=__doc__)
    ap.add_argument("--domain", type=cliargs.number(0, 230, integer=True), default=0, help="DDS domain id")
    ap.add_argument("--seconds", type=cliargs.number(0, 1e6, lo_open=True, unit="s"), default=10.0,
                    help="viewing time (s)")
    ap.add_argument("--fps", type=cliargs.number(0, 240, lo_open=True, unit="Hz"), default=10.0,
                    help="frames drawn per second (Hz)")
    ap.add_argument("--out", type=Path, default=Path("build/viewer"))
    ap.add_argument("--window", action="store_true", help="open a window (needs a display)")
    args = ap.parse_args(argv)
    window = args.window and bool(os.environ.get("DISPLAY"))
    if args.window and not window:
        print("[viewer] no DISPLAY: writing PNG frames instead of opening a window")
    frames = run(args.domain, args.seconds, args.fps, None if window else args.out, window)
    return 0 if (frames or window) else 1


if __name__ == "__main__":
    sys.exit(main())
