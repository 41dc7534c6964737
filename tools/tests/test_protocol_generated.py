"""Generated files are fresh (the same check tools/ci.d/10-protocol.sh runs) and the generator's spec checks give
clear errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GEN = ROOT / "protocol" / "generator" / "generate.py"
OUTPUTS = [
    "protocol/include/protocol/spec_enums.hpp",
    "protocol/include/protocol/spec_board.hpp",
    "protocol/include/protocol/spec_registers.hpp",
    "protocol/include/protocol/spec_messages.hpp",
    "protocol/include/protocol/spec_testing.hpp",
    "tools/hapticsim/protocol/_spec.py",
    "protocol/generated/hapticsim.dbc",
    "protocol/README.md",
]


def test_generated_files_are_fresh(tmp_path: Path) -> None:
    subprocess.run([sys.executable, str(GEN), "--out", str(tmp_path)], check=True)
    for rel in OUTPUTS:
        assert (tmp_path / rel).read_text() == (ROOT / rel).read_text(), f"{rel} is stale: run {GEN.relative_to(ROOT)}"


@pytest.mark.parametrize("edit,needle", [
    (("id: 0x040", "id: 0x010"), "is used twice"),
    (("of: board_state}", "of: board_statez}"), "enum 'board_statez' is not defined"),
    (("base: i16, scale: 1.0e-3, unit: N, count: 3", "base: f64, scale: 1.0e-3, unit: N, count: 3"), "fixed base 'f64'"),
    (("max: stream_nodes}", "max: 40}"), "does not fit one CAN FD frame"),
    (("patch_state: 1000, ring_update: 20", "patch_state: 2000, ring_update: 20"), "exceeds the limit 40 %"),
    (("idle: {arm: ready, fault: fault}", "idle: {arm: readyy, fault: fault}"), "'readyy' is not a board_state"),
    (("idle: {arm: ready, fault: fault}", "idle: {arms: ready, fault: fault}"), "'arms' is not a board_event"),
    (("    step: {lockstep: true}\n", ""), "every command_op needs an entry"),
    (("default: 8.0, writable_in: not_driving", "default: 8.0, writable_in: not_drivin"),
     "writable_in 'not_drivin' is not a state set"),
    (("feature: cutting, doc:", "feature: cuting, doc:"), "feature 'cuting' is not a feature_bits bit"),
    (("needs_reset: [stack_guard, self_test]", "needs_reset: [stack_guard, self_tests]"), "'self_tests' is not a bit"),
    (("shift: {at: [0, 3], max: 12}", "shift: {at: [0, 3], max: 16}"), "max 16 does not fit 4 bits"),
    (("saturated: {at: 7}", "saturated: {at: 3}"), "overlaps another subfield"),
    (("valid: {not: [-128]}", "valid: {nott: [-128]}"), "valid keys ['nott']"),
    (("valid: {max: 1}", "valid: {max: 300}"), "outside u8"),
    (("within: patch_ring}", "within: patch_rings}"), "'patch_rings' is not a capacity"),
])
def test_spec_errors_are_clear(tmp_path: Path, edit: tuple[str, str], needle: str) -> None:
    text = (ROOT / "protocol" / "spec" / "messages.yaml").read_text()
    assert edit[0] in text
    bad = tmp_path / "messages.yaml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    r = subprocess.run([sys.executable, str(GEN), "--spec", str(bad), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "messages.yaml" in r.stderr
