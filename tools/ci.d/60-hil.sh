#!/usr/bin/env bash
# The hardware-in-the-loop suite against the firmware image in QEMU (the image 50-firmware.sh just built; UART0
# bridged to the virtual bus, UART1 the sensor link that carries the tool pose), report in build/hil-report/qemu/.
# The emulator device is the suite's default and runs in the main pytest step of tools/run-tests (pytest.ini
# collects hil_tests/), report in build/hil-report/emulator/; running it here too would only repeat that run.
# HIL_DEVICES="emulator qemu" runs both here (e.g. by hand). The real-bus path (--device can) needs a board; its
# configuration parsing runs in both runs on python-can's virtual interface.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
ELF=build/fw-qemu/firmware/board/qemu-mps2-an386/hapticsim_fw_qemu.elf
if [[ -z "${HAPTICSIM_QEMU_ELF:-}" ]]; then
  if [[ ! -f "$ELF" ]]; then
    echo "60-hil: no QEMU image at $ELF (50-firmware.sh builds it); set HAPTICSIM_QEMU_ELF" >&2
    exit 1
  fi
  export HAPTICSIM_QEMU_ELF="$ROOT/$ELF"
fi
PY="$ROOT/.venv/bin/python"
rc=0
for device in ${HIL_DEVICES:-qemu}; do
  start=$(date +%s)
  "$PY" -m pytest -q -p no:cacheprovider -W ignore::DeprecationWarning hil_tests --device "$device" \
    --hil-report "build/hil-report/$device" || rc=1
  echo "60-hil: --device $device took $(( $(date +%s) - start )) s (report build/hil-report/$device/report.md)"
done
exit $rc
