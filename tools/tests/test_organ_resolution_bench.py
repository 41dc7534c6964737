"""hapticsim.organ_resolution_bench at a small size: the press meets the organ at every resolution (a press that
misses the surface, or a tool axis pointing the wrong way, feels 0 N), and the spread against the finest mesh is
what the table says and stays within the bound of the coarse meshes.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from hapticsim import organ_resolution_bench as bench

BUILD = bench.ROOT / "build" / "host"

pytestmark = [
    pytest.mark.skipif(not (BUILD / "host/contact/hapticsim-contact-reference").is_file(),
                       reason="hapticsim-contact-reference not built"),
    pytest.mark.skipif(not (BUILD / "host/mesh/hapticsim-scene-info").is_file(), reason="hapticsim-scene-info not built"),
    pytest.mark.timeout(300),
]


def test_the_same_press_is_felt_at_every_resolution(tmp_path: Path) -> None:
    scene = (bench.ROOT / "host" / "scenes" / "organ_cm.toml").read_text()
    rows = [bench.measure(BUILD, scene, s, 0.004) for s in (2, 3)]
    for r in rows:
        # The probe starts 2 mm above the surface (no force) and is in contact at the press depth.
        assert r.forces[0] == 0.0 and r.force > 0.02, (r.subdivisions, r.forces)
        assert r.nodes == 10 * 4**r.subdivisions + 2
        # Deeper is harder: the force grows along the press once in contact.
        touched = [f for f in r.forces if f > 0]
        assert touched == sorted(touched), r.forces
    s = bench.spread(rows)
    print(bench.table(rows, 0.004))
    # Meshes 13.5 mm and 6.8 mm apart on a 12 cm organ: the probe pushes one face, whose area shrinks 4x per
    # subdivision, so the coarse pair differs by the face's own home springs; bounded, not equal.
    assert 0 < s < 1.0, s


def test_the_bench_prints_its_table_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "res.png"
    assert bench.main(["--subdivisions", "1", "2", "--per-node", "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert "physical: largest difference against the finest" in out and " / finest" in out
    assert "per-node: largest difference against the finest" in out
    assert png.is_file() and png.stat().st_size > 1000


def test_bad_arguments_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench.main(["--depth", "-1"]) == 2
    assert bench.main(["--subdivisions", "9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["organ_resolution_bench: --depth -1.0: expected a depth > 0 (m)",
                   "organ_resolution_bench: --subdivisions 9: expected 0..6"]


def test_the_per_node_form_takes_the_physical_forms_means() -> None:
    scene = (bench.ROOT / "host" / "scenes" / "organ_cm.toml").read_text()
    info = ("  mass 0.2 kg (0.00036893 kg per node), bbox ...\n"
            "  material ks 52.5454 N/m, kd 0.0192229 N s/m, kr 0.95, home ks 11.0679 N/m, home kd 0.0127801 N s/m, cut 0 N\n")
    text = bench.per_node_scene(scene, info)
    assert "youngs_modulus" not in text and "areal_density" not in text
    for line in ("node_mass = 0.00036893", "ks = 52.5454", "kd = 0.0192229", "kr = 0.95", "home_ks = 11.0679",
                 "home_kd = 0.0127801"):
        assert line in text.splitlines(), line
    assert "[[tool]]" in text
