"""Drawing of one simulator frame (mesh, tool, force bar chart [0027]) with matplotlib; used by the live viewer
and by the report tool, so both show the same picture."""

from __future__ import annotations

from dataclasses import dataclass, field

import matplotlib

matplotlib.use("Agg") if matplotlib.get_backend().lower() != "agg" and not matplotlib.is_interactive() else None
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


@dataclass
class FrameState:
    """The newest state of everything a frame shows."""

    triangles: dict[int, np.ndarray] = field(default_factory=dict)  # object -> (F, 3) node indices
    rest: dict[int, np.ndarray] = field(default_factory=dict)  # object -> (N, 3) first positions seen
    positions: dict[int, np.ndarray] = field(default_factory=dict)  # object -> (N, 3) newest positions
    tool_point: dict[int, np.ndarray] = field(default_factory=dict)
    tool_axis: dict[int, np.ndarray] = field(default_factory=dict)
    force: dict[int, np.ndarray] = field(default_factory=dict)  # tool -> (3,)
    normal: dict[int, float] = field(default_factory=dict)
    sim_time_s: float = 0.0

    def set_positions(self, object_id: int, xyz: np.ndarray) -> None:
        pts = np.asarray(xyz, dtype=float).reshape(-1, 3)
        rest = self.rest.get(object_id)
        if rest is None:
            self.rest[object_id] = pts.copy()
        elif rest.shape != pts.shape:
            # A cut added (or compacted) nodes: the old ones keep their rest, new ones start where they are.
            n_old = min(len(rest), len(pts))
            self.rest[object_id] = np.concatenate([rest[:n_old], pts[n_old:]])
        self.positions[object_id] = pts


def new_figure() -> tuple[Figure, object, object]:
    fig = plt.figure(figsize=(9, 5))
    ax3d = fig.add_axes((0.0, 0.0, 0.68, 1.0), projection="3d")
    axbar = fig.add_axes((0.76, 0.12, 0.2, 0.76))
    return fig, ax3d, axbar


def draw(fig: Figure, ax3d: object, axbar: object, st: FrameState, force_scale_n: float = 2.0) -> None:
    """Redraws the frame: mesh coloured by displacement from rest, tool axis, force bar chart."""
    ax3d.cla()  # type: ignore[attr-defined]
    axbar.cla()  # type: ignore[attr-defined]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for oid, pts in st.positions.items():
        tris = st.triangles.get(oid)
        if tris is None or len(tris) == 0 or tris.max() >= len(pts):
            continue
        disp = np.linalg.norm(pts - st.rest[oid], axis=1)
        face_disp = disp[tris].mean(axis=1)
        surf = ax3d.plot_trisurf(pts[:, 0], pts[:, 1], pts[:, 2], triangles=tris,  # type: ignore[attr-defined]
                                 cmap="viridis", linewidth=0.1, edgecolor="k", alpha=0.9)
        surf.set_array(face_disp)
        surf.set_clim(0.0, max(float(face_disp.max()), 1e-9))
        lo = np.minimum(lo, pts.min(axis=0))
        hi = np.maximum(hi, pts.max(axis=0))
    for tid, p in st.tool_point.items():
        a = st.tool_axis.get(tid, np.array([0.0, 0.0, -1.0]))
        span = float(np.max(hi - lo)) if np.all(np.isfinite(hi - lo)) else 0.05
        tail = p - a * 0.4 * max(span, 1e-3)
        ax3d.plot([tail[0], p[0]], [tail[1], p[1]], [tail[2], p[2]], color="red", lw=3)  # type: ignore[attr-defined]
    if np.all(np.isfinite(lo)):
        c = (lo + hi) / 2
        r = max(float(np.max(hi - lo)) / 2, 1e-3)
        ax3d.set_xlim(c[0] - r, c[0] + r)  # type: ignore[attr-defined]
        ax3d.set_ylim(c[1] - r, c[1] + r)  # type: ignore[attr-defined]
        ax3d.set_zlim(c[2] - r, c[2] + r)  # type: ignore[attr-defined]
    ax3d.set_title(f"t = {st.sim_time_s:7.3f} s")  # type: ignore[attr-defined]
    tools = sorted(st.force)
    mags = [float(np.linalg.norm(st.force[t])) for t in tools]
    normals = [abs(st.normal.get(t, 0.0)) for t in tools]
    x = np.arange(len(tools))
    axbar.bar(x - 0.2, mags, width=0.4, label="|F|")  # type: ignore[attr-defined]
    axbar.bar(x + 0.2, normals, width=0.4, label="normal")  # type: ignore[attr-defined]
    axbar.set_xticks(x, [f"tool {t}" for t in tools])  # type: ignore[attr-defined]
    axbar.set_ylim(0, max([force_scale_n, *mags]) * 1.1)  # type: ignore[attr-defined]
    axbar.set_ylabel("force (N)")  # type: ignore[attr-defined]
    axbar.legend(loc="upper right", fontsize=8)  # type: ignore[attr-defined]
    axbar.set_title("haptic force")  # type: ignore[attr-defined]
