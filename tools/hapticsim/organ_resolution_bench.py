"""The same press on the same organ meshed at several resolutions (host/scenes/organ_cm.toml's material in
physical units): the converged full-mesh force (hapticsim-contact-reference) while the probe presses `depth`
straight down into the surface at the scene's contact point, per resolution, against the finest.

The table gives, per resolution (the organ_mesh icosphere's subdivisions): nodes, faces, mean edge, the force at
the press depth, its ratio to the finest mesh's and the reference's run time (the finest's is the baseline);
the PNG the force against the depth for each. --per-node adds the same presses with the per-node and per-edge form
(node_mass, ks, kd, home_ks, home_kd) set to the physical form's means on the coarsest mesh: what a material tuned
on one mesh gives on the others. The probe pushes one face (push_face), whose area shrinks 4x per subdivision, and
the face's own home springs carry much of a press on a coarse mesh: a point press on a membrane over home springs
depends on the pushed area, so the physical form's forces converge as the mesh refines rather than agree. Run:
    python -m hapticsim.organ_resolution_bench [--depth 0.004] [--subdivisions 3 4] [--per-node] [--png FILE]
"""

from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from hapticsim.organ_mesh import organ

ROOT = Path(__file__).resolve().parents[2]
STEPS = 20  # press samples from 2 mm above the contact point to the press depth


@dataclass
class Row:
    form: str  # "physical" (the scene's material) or "per-node"
    subdivisions: int
    nodes: int
    faces: int
    mean_edge: float  # m
    depths: list[float]  # m below the contact point
    forces: list[float]  # N, along the contact face normal (0 before contact)
    seconds: float  # the reference's run time

    @property
    def force(self) -> float:
        return self.forces[-1]


def obj_text(subdivisions: int) -> str:
    nodes, faces = organ(subdivisions)
    return "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in nodes) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)


def per_node_scene(scene_text: str, info: str) -> str:
    """The scene with its [object.material] replaced by per-node and per-edge constants: the means hapticsim-scene-info
    printed for the physical form (`info`), the same kr."""
    m = re.search(r"\(([\d.e+-]+) kg per node\).*?material ks ([\d.e+-]+) N/m, kd ([\d.e+-]+) N s/m, kr ([\d.e+-]+), "
                  r"home ks ([\d.e+-]+) N/m, home kd ([\d.e+-]+) N s/m", info, re.S)
    if m is None:
        raise RuntimeError(f"hapticsim-scene-info printed no material means:\n{info}")
    mass, ks, kd, kr, hks, hkd = m.groups()
    material = (f"[object.material]\nnode_mass = {mass}\nks = {ks}\nkd = {kd}\nkr = {kr}\nhome_ks = {hks}\n"
                f"home_kd = {hkd}\n\n")
    return re.sub(r"\[object\.material\].*?\n\n", lambda _: material, scene_text, count=1, flags=re.S)


def scene_info(build: Path, scene: Path, subdivisions: int) -> str:
    info = subprocess.run([str(build / "host" / "mesh" / "hapticsim-scene-info"), str(scene)], capture_output=True,
                          text=True, check=False)
    if info.returncode != 0:
        raise RuntimeError(f"hapticsim-scene-info refused subdivisions {subdivisions}: {info.stderr.strip()}")
    return info.stdout


def coarsest_means(build: Path, scene_text: str, subdivisions: int) -> str:
    """hapticsim-scene-info's report of the scene on the organ at `subdivisions`."""
    with tempfile.TemporaryDirectory(prefix="hapticsim-organ-res-") as d:
        (Path(d) / "meshes").mkdir()
        (Path(d) / "meshes" / "organ_cm.obj").write_text(obj_text(subdivisions))
        (Path(d) / "organ.toml").write_text(scene_text)
        return scene_info(build, Path(d) / "organ.toml", subdivisions)


def measure(build: Path, scene_text: str, subdivisions: int, depth: float, form: str = "physical") -> Row:
    with tempfile.TemporaryDirectory(prefix="hapticsim-organ-res-") as d:
        (Path(d) / "meshes").mkdir()
        (Path(d) / "meshes" / "organ_cm.obj").write_text(obj_text(subdivisions))
        scene = Path(d) / "organ.toml"
        scene.write_text(scene_text)
        info = scene_info(build, scene, subdivisions)
        q = re.search(r"quality: (\d+) nodes, (\d+) faces.*\(mean ([\d.e+-]+)\)", info)
        cp = re.search(r"contact point: ([-\d.e+]+),([-\d.e+]+),([-\d.e+]+)", info)
        if q is None or cp is None:
            raise RuntimeError(f"hapticsim-scene-info printed no quality or contact point line:\n{info}")
        x, y, z = (float(cp.group(k)) for k in (1, 2, 3))
        # The tool axis points from the tip to the handle (+z: the probe comes down from above).
        depths = [-0.002 + (depth + 0.002) * i / STEPS for i in range(STEPS + 1)]
        rows = ["t,x,y,z,ax,ay,az"] + [f"{i * 0.01:g},{x!r},{y!r},{z - dd!r},0,0,1" for i, dd in enumerate(depths)]
        (Path(d) / "press.csv").write_text("\n".join(rows) + "\n")
        t0 = time.perf_counter()
        r = subprocess.run([str(build / "host" / "contact" / "hapticsim-contact-reference"), "--scene", str(scene),
                            "--trajectory", str(Path(d) / "press.csv")], capture_output=True, text=True, check=False)
        seconds = time.perf_counter() - t0
        if r.returncode != 0:
            raise RuntimeError(f"hapticsim-contact-reference failed on subdivisions {subdivisions}: {r.stderr.strip()}")
        out = [line.split(",") for line in r.stdout.strip().splitlines()[1:]]
        forces = [float(c[6]) if c[4] == "1" else 0.0 for c in out]  # fn: along the contact face's outward normal
        return Row(form, subdivisions, int(q.group(1)), int(q.group(2)), float(q.group(3)), depths, forces, seconds)


def spread(rows: list[Row]) -> float:
    """The largest |F - F_finest| / F_finest at the press depth over rows of one form, finest last (inf when the
    finest feels nothing)."""
    ref = rows[-1].force
    return max(abs(r.force - ref) for r in rows) / ref if ref > 0 else math.inf


def forms(rows: list[Row]) -> dict[str, list[Row]]:
    out: dict[str, list[Row]] = {}
    for r in rows:
        out.setdefault(r.form, []).append(r)
    return out


def table(rows: list[Row], depth: float) -> str:
    lines = [f"same press ({depth * 1e3:g} mm below the contact point) on organ_cm at several resolutions, "
             "baseline: the finest mesh of each material form",
             f"{'material':>9} {'subdiv':>6} {'nodes':>7} {'faces':>7} {'mean edge mm':>12} {'force N':>9} "
             f"{'/ finest':>8} {'run s':>7} {'/ finest':>8}"]
    for form, group in forms(rows).items():
        ref = group[-1]
        for r in group:
            ratio = r.force / ref.force if ref.force > 0 else math.inf
            lines.append(f"{form:>9} {r.subdivisions:>6} {r.nodes:>7} {r.faces:>7} {r.mean_edge * 1e3:>12.2f} "
                         f"{r.force:>9.4f} {ratio:>8.3f} {r.seconds:>7.2f} {r.seconds / ref.seconds:>8.3f}")
    for form, group in forms(rows).items():
        lines.append(f"{form}: largest difference against the finest: {spread(group) * 100:.1f} %")
    return "\n".join(lines)


def plot(rows: list[Row], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        ax.plot([d * 1e3 for d in r.depths], r.forces, marker="." if r.form == "physical" else "x",
                linestyle="-" if r.form == "physical" else "--",
                label=f"{r.form}, subdivisions {r.subdivisions}: {r.nodes} nodes, mean edge {r.mean_edge * 1e3:.1f} mm")
    ax.set_xlabel("press depth below the contact point (mm)")
    ax.set_ylabel("force along the face normal (N)")
    ax.set_title("organ_cm: the same press at several resolutions")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hapticsim.organ_resolution_bench", description=__doc__.splitlines()[0])
    ap.add_argument("--depth", type=float, default=0.004, help="press depth below the surface, m (> 0)")
    ap.add_argument("--subdivisions", type=int, nargs="+", default=[3, 4], help="icosphere subdivisions, 0..6")
    ap.add_argument("--scene", type=Path, default=ROOT / "host" / "scenes" / "organ_cm.toml",
                    help="the scene whose material and contact point are used (its mesh is replaced)")
    ap.add_argument("--per-node", action="store_true",
                    help="also the per-node form with the physical form's means on the coarsest mesh")
    ap.add_argument("--png", type=Path, default=ROOT / "build" / "organ_resolution" / "organ_resolution.png")
    args = ap.parse_args(argv)
    if not args.depth > 0:
        print(f"organ_resolution_bench: --depth {args.depth}: expected a depth > 0 (m)", file=sys.stderr)
        return 2
    bad = [s for s in args.subdivisions if not 0 <= s <= 6]
    if bad:
        print(f"organ_resolution_bench: --subdivisions {bad[0]}: expected 0..6", file=sys.stderr)
        return 2
    build = Path(os.environ.get("HAPTICSIM_BUILD_DIR", ROOT / "build" / "host"))
    for tool in ("host/contact/hapticsim-contact-reference", "host/mesh/hapticsim-scene-info"):
        if not (build / tool).is_file():
            print(f"organ_resolution_bench: {build / tool} is not built (cmake --build --preset host)", file=sys.stderr)
            return 2
    try:
        scene_text = args.scene.read_text()
    except OSError as e:
        print(f"organ_resolution_bench: {args.scene}: {e.strerror}", file=sys.stderr)
        return 2
    subs = sorted(set(args.subdivisions))
    try:
        rows = [measure(build, scene_text, s, args.depth) for s in subs]
        if args.per_node:
            per_node = per_node_scene(scene_text, coarsest_means(build, scene_text, subs[0]))
            rows += [measure(build, per_node, s, args.depth, "per-node") for s in subs]
    except RuntimeError as e:
        print(f"organ_resolution_bench: {e}", file=sys.stderr)
        return 2
    print(table(rows, args.depth))
    plot(rows, args.png)
    print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
