#!/usr/bin/env bash
# The hardware-in-the-loop suite against the firmware image in QEMU (the emulator device runs in the main pytest
# step, the suite's default). Uses the image 50-firmware.sh just built; the tests skip with the reason when the
# image does not speak the protocol (or another version of it) over the UART bridge.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
ELF=build/fw-qemu/firmware/board/qemu-mps2-an386/hapticsim_fw_qemu.elf
if [[ -z "${HAPTICSIM_QEMU_ELF:-}" && -f "$ELF" ]]; then
  export HAPTICSIM_QEMU_ELF="$ROOT/$ELF"
fi
"$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider hil_tests --device qemu --hil-report build/hil-report-qemu
