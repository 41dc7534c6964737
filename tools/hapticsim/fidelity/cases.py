"""The fidelity benchmark's trajectories and materials ([0087]-[0101] techniques on each).

A case is a scene (an example scene, or one with its material changed), a scripted hand trajectory of the
emulator (tools/hapticsim/emulator/scenarios.py) and where on the surface it presses (inside a face, on a
node, mid-edge: hapticsim --suggest-contact --contact-kind).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from hapticsim.vbus.server_process import repo_root

SCENES = repo_root() / "host" / "scenes"
TECHNIQUES = ("sticky_node", "shrink_face", "push_face")


@dataclass(frozen=True)
class Case:
    name: str
    scene: str                 # file in host/scenes
    scenario: str              # emulator scenario
    seconds: float
    contact_kind: str = "face"
    material: dict[str, float] = field(default_factory=dict)  # [object.material] keys to replace
    policy: str = ""           # [solver] policy to set (a stiffer or lighter material needs substeps)
    quick: bool = False        # part of the CI run
    note: str = ""


CASES: tuple[Case, ...] = (
    Case("press", "grid.toml", "press", 1.2, quick=True),
    Case("press on a node", "grid.toml", "press", 1.2, contact_kind="node"),
    Case("press on an edge", "grid.toml", "press", 1.2, contact_kind="edge"),
    Case("slow slide", "grid.toml", "press-slide", 2.9, quick=True),
    Case("fast slide", "grid.toml", "slide-fast", 1.9),
    Case("lift-off", "grid.toml", "lift-off", 1.6),
    Case("stiff 5000 N/m", "grid.toml", "press-slide", 2.9, material={"ks": 5000.0}, policy="substep"),
    Case("light nodes", "grid.toml", "press-slide", 2.9, material={"node_mass": 5e-5}, policy="substep"),
    Case("layered organ", "layered_organ.toml", "press-slide", 2.9,
         note="truth on the outer surface alone: the reference takes one object"),
    Case("disc", "default.toml", "press-slide", 2.9),
    Case("cutting stroke", "default.toml", "cut", 2.9, note="compared up to the first cut (topology change)"),
)


def scene_variant(case: Case, technique: str, out: Path) -> Path:
    """The case's scene with every tool's technique set to `technique` and its material keys replaced."""
    text = (SCENES / case.scene).read_text()
    text = re.sub(r'technique\s*=\s*"[a-z_]+"', f'technique = "{technique}"', text)
    for key, value in case.material.items():
        text, n = re.subn(rf"(?m)^{key}\s*=\s*[-+0-9.eE]+", f"{key} = {value!r}", text)
        if n == 0:
            raise ValueError(f"{case.scene}: material key {key!r} not found")
    if case.policy:
        text, n = re.subn(r'(?m)^policy\s*=\s*"[a-z_]+"', f'policy = "{case.policy}"', text)
        if n == 0:
            raise ValueError(f"{case.scene}: no [solver] policy to set")
    out.mkdir(parents=True, exist_ok=True)
    p = out / case.scene
    p.write_text(text)
    # Relative mesh paths in the scene resolve next to it: the variant needs the scene folder's meshes.
    meshes = SCENES / "meshes"
    link = out / "meshes"
    if meshes.is_dir() and not link.exists():
        link.symlink_to(meshes)
    return p
