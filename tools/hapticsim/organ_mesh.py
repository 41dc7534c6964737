"""A closed organ-like surface as another tool would export it: centimetres, Y-up, off-centre.

An icosphere (subdivided `subdivisions` times) deformed into a bean: semi-axes 6 x 3 x 4 cm (x, up y, z), a
dent on one side and a bulge on the other, centred at (40, 12, -25) cm. Writes a Wavefront OBJ (v and f
records, faces counter-clockwise seen from outside). Run: python -m hapticsim.organ_mesh OUT.obj [--subdivisions S]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

Vec = tuple[float, float, float]


def icosphere(subdivisions: int) -> tuple[list[Vec], list[tuple[int, int, int]]]:
    t = (1.0 + math.sqrt(5.0)) / 2.0
    raw = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
           (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    nodes: list[Vec] = []
    for x, y, z in raw:
        n = math.sqrt(x * x + y * y + z * z)
        nodes.append((x / n, y / n, z / n))
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
             (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        mid: dict[tuple[int, int], int] = {}

        def midpoint(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = tuple((nodes[a][k] + nodes[b][k]) / 2 for k in range(3))
                n = math.sqrt(sum(c * c for c in p))
                nodes.append((p[0] / n, p[1] / n, p[2] / n))
                mid[key] = len(nodes) - 1
            return mid[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return nodes, faces


def organ(subdivisions: int) -> tuple[list[Vec], list[tuple[int, int, int]]]:
    nodes, faces = icosphere(subdivisions)
    out = []
    for x, y, z in nodes:
        r = 1.0 - 0.25 * math.exp(-((z - 0.9) ** 2 + x * x) / 0.2) + 0.1 * math.exp(-((z + 0.8) ** 2) / 0.3)
        out.append((40.0 + 6.0 * x * r, 12.0 + 3.0 * y * r, -25.0 + 4.0 * z * r))
    return out, faces


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hapticsim.organ_mesh", description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--subdivisions", type=int, choices=range(0, 6), default=3)
    args = ap.parse_args(argv)
    nodes, faces = organ(args.subdivisions)
    lines = [f"# organ_mesh.py --subdivisions {args.subdivisions}: cm, Y-up"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in nodes]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
