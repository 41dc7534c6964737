#!/usr/bin/env bash
# The hardware-in-the-loop suite against the firmware: the native board (hapticsim-board-native, the firmware
# application built by the host preset, on the virtual bus and ticking in real time; report in
# build/hil-report/native/) and the image in QEMU (the image 50-firmware.sh just built; UART0 bridged to the
# virtual bus, UART1 the sensor link that carries the tool pose), report in build/hil-report/qemu/.
# The emulator device is the suite's default and runs in the main pytest step of tools/run-tests (pytest.ini
# collects hil_tests/), report in build/hil-report/emulator/; running it here too would only repeat that run.
# HIL_DEVICES="emulator native qemu" runs all three here (e.g. by hand). The real-bus path (--device can) needs a
# board; its configuration parsing runs in every run on python-can's virtual interface.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
DEVICES="${HIL_DEVICES:-native qemu}"
wants() { [[ " $DEVICES " == *" $1 "* ]]; }
ELF=build/fw-qemu/firmware/board/qemu-mps2-an386/hapticsim_fw_qemu.elf
if wants qemu && [[ -z "${HAPTICSIM_QEMU_ELF:-}" ]]; then
  if [[ ! -f "$ELF" ]]; then
    echo "60-hil: no QEMU image at $ELF (50-firmware.sh builds it); set HAPTICSIM_QEMU_ELF" >&2
    exit 1
  fi
  export HAPTICSIM_QEMU_ELF="$ROOT/$ELF"
fi
NATIVE=build/host/firmware/board/host/hapticsim-board-native
if wants native && [[ -z "${HAPTICSIM_NATIVE_BIN:-}" ]]; then
  if [[ ! -x "$NATIVE" ]]; then
    echo "60-hil: no native board at $NATIVE (the host preset builds it); set HAPTICSIM_NATIVE_BIN" >&2
    exit 1
  fi
  export HAPTICSIM_NATIVE_BIN="$ROOT/$NATIVE"
fi
PY="$ROOT/.venv/bin/python"
rc=0
for device in $DEVICES; do
  start=$(date +%s)
  "$PY" -m pytest -q -p no:cacheprovider -W ignore::DeprecationWarning hil_tests --device "$device" \
    --hil-report "build/hil-report/$device" || rc=1
  echo "60-hil: --device $device took $(( $(date +%s) - start )) s (report build/hil-report/$device/report.md)"
done
exit $rc
