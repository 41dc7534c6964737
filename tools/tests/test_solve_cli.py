"""hapticsim-solve: a scene run offline (pinned and prescribed nodes) against its converged static equilibrium,
in the user's metric (RMS over every free node, wall time). Skipped when the command is not built."""
from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import pytest

from hapticsim.vbus.server_process import repo_root

ROOT = repo_root()
SOLVE = ROOT / "build" / "host" / "host" / "physics" / "hapticsim-solve"
GRID = ROOT / "host" / "scenes" / "grid.toml"  # 24 x 16 cells: 25 x 17 nodes, row by row
CENTRE = 8 * 25 + 12

pytestmark = [pytest.mark.skipif(not SOLVE.exists(), reason="hapticsim-solve not built"), pytest.mark.timeout(120)]


def solve(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(SOLVE), *args], capture_output=True, text=True, timeout=100)


def rows(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


# Method 300 stops where block 360's displacement threshold freezes every node (the scene's 1e-7 m per step);
# the whole mesh keeps relaxing.
@pytest.mark.parametrize("mode,reduction", [("active", 0.2), ("full", 0.02)])
def test_a_pinned_membrane_poke_converges_to_the_static_equilibrium(tmp_path: Path, mode: str,
                                                                      reduction: float) -> None:
    out = tmp_path / "state.csv"
    r = solve(str(GRID), "--pin", "boundary", "--poke", f"{CENTRE},0,0,-0.002", "--seconds", "1", "--mode", mode,
              "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "hapticsim-solve: stability: " in r.stderr and ": kept" in r.stderr  # the decision scene-info prints
    assert "1 prescribed (largest 0.002 m)" in r.stdout
    assert "reference: static equilibrium" in r.stdout
    assert "time to 1 % of the largest prescribed displacement" in r.stdout and "s wall" in r.stdout
    s = rows(out)
    assert list(s[0]) == ["t_s", "wall_s", "rms_error_m", "max_error_m", "moving_nodes"]
    assert s[-1]["t_s"] == pytest.approx(1.0, abs=1e-3)
    assert all(b["wall_s"] >= a["wall_s"] for a, b in zip(s, s[1:]))
    # The run relaxes toward the reference: the RMS error over the free nodes falls.
    assert s[-1]["rms_error_m"] < reduction * s[0]["rms_error_m"], (s[0], s[-1])


def test_pins_and_displacements_from_csv_files(tmp_path: Path) -> None:
    pins = tmp_path / "pins.csv"
    pins.write_text("node\n" + "".join(f"{i}\n" for i in range(25)))  # the first row of the grid
    moves = tmp_path / "moves.csv"
    moves.write_text("node,dx,dy,dz\n# the far row lifted 1 mm\n" + "".join(f"{16 * 25 + i},0,0,0.001\n" for i in range(25)))
    r = solve(str(GRID), "--pin", str(pins), "--displace", str(moves), "--seconds", "0.2", "--mode", "full")
    assert r.returncode == 0, r.stderr
    assert "425 nodes, 25 pinned, 25 prescribed (largest 0.001 m)" in r.stdout, r.stdout
    # A pinned node that is also prescribed counts as prescribed.
    r = solve(str(GRID), "--pin", "boundary", "--poke", "0,0,0,0.001", "--seconds", "0.01")
    assert r.returncode == 0 and "79 pinned, 1 prescribed" in r.stdout, r.stdout


@pytest.mark.parametrize("args,expected", [
    (["--poke", "9999,0,0,0.001"], "--poke: node 9999: expected an integer node index in 0 .. 424"),
    (["--poke", "1,0,0"], "--poke '1,0,0': expected NODE,DX,DY,DZ"),
    (["--poke", "1,0,x,0"], "--poke: 'x': expected a finite number"),
    (["--pin", "boundary"], "nothing prescribed: give --poke or --displace"),
    (["--poke", "1,0,0,0.001", "--mode", "fast"], "--mode 'fast': expected active or full"),
    (["--poke", "1,0,0,0.001", "--pin", "/nonexistent/pins.csv"], "/nonexistent/pins.csv: cannot read the file"),
])
def test_bad_input_is_one_line_naming_the_value(args: list[str], expected: str) -> None:
    r = solve(str(GRID), *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert expected in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_a_csv_row_of_the_wrong_width_names_its_file_and_line(tmp_path: Path) -> None:
    moves = tmp_path / "moves.csv"
    moves.write_text("node,dx,dy,dz\n5,0,0,0.001\n6,0,0\n")
    r = solve(str(GRID), "--displace", str(moves))
    assert r.returncode == 2
    assert f"{moves}:3: 3 values: expected 4 (node,dx,dy,dz)" in r.stderr


def test_a_scene_its_policy_refuses_is_not_run() -> None:
    r = solve(str(ROOT / "host" / "physics" / "tests" / "scenes" / "light_nodes_refuse.toml"), "--poke", "0,0,0,0.001")
    assert r.returncode == 3
    assert "policy refuse: refused" in r.stderr
    assert r.stdout == ""
