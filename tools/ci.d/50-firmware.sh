#!/usr/bin/env bash
# Firmware images: build both cross targets, run the QEMU image's self test and fault scenarios under
# semihosting (each with a timeout; the exit status is the verdict), the bus smoke test and the software-in-the-loop
# test through the virtual bus (firmware/tools/qemu_sil.py, run and lock-step), check the image layouts, and print
# the size / stack / cycle report (firmware/tools/fw_report.py).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
JOBS="${HAPTICSIM_JOBS:-2}"
PY="${ROOT}/.venv/bin/python"
[[ -x "$PY" ]] || PY=python3
# protocol/ brings the generated codec the bus glue uses; HAPTICSIM_FW_COMPONENTS=firmware builds without it.
COMPONENTS="${HAPTICSIM_FW_COMPONENTS:-protocol;firmware}"

for preset in fw-qemu fw-stm32g474; do
  echo "-- build $preset"
  cmake --preset "$preset" -DHAPTICSIM_COMPONENTS="$COMPONENTS" >/dev/null
  cmake --build --preset "$preset" -j "$JOBS"
done

QEMU_ELF=build/fw-qemu/firmware/board/qemu-mps2-an386/hapticsim_fw_qemu.elf
STM32_ELF=build/fw-stm32g474/firmware/board/stm32g474/hapticsim_fw_stm32g474.elf
OUT=build/fw-qemu/ci
mkdir -p "$OUT"

# run_qemu SCENARIO EXPECTED_STATUS [GREP_PATTERN]
run_qemu() {
  local scenario=$1 expected=$2 pattern=${3:-}
  local log="$OUT/$scenario.log" uart="$OUT/$scenario.uart"
  set +e
  timeout 120 qemu-system-arm -M mps2-an386 -nographic -nic none -monitor none -icount shift=0 \
    -serial "file:$uart" -semihosting-config "enable=on,target=native,arg=$scenario" \
    -kernel "$QEMU_ELF" >"$log" 2>&1
  local rc=$?
  set -e
  if [[ $rc -ne $expected ]]; then
    echo "FAIL qemu $scenario: exit $rc, expected $expected"; cat "$log"; return 1
  fi
  if [[ -n "$pattern" ]] && ! grep -q -- "$pattern" "$log"; then
    echo "FAIL qemu $scenario: output lacks '$pattern'"; cat "$log"; return 1
  fi
  echo "ok   qemu $scenario (exit $rc)"
}

run_qemu selftest 0 "SELFTEST PASSED"
grep -h "SELFTEST\|BUILD_ID\|STACK" "$OUT/selftest.log"
grep -q "hapticsim-uart0-ok" "$OUT/selftest.uart" || { echo "FAIL qemu selftest: no UART0 output"; exit 1; }
echo "ok   qemu UART0 bytes reached the host side"
run_qemu fault 101 "outputs_off=1"
run_qemu heap 102 "FATAL cause=2"
run_qemu stack 101 "outputs_off=1"
# The overflow must be caught by the MPU guard region (MemManage status byte of CFSR non-zero), not by luck.
grep -Eq 'cfsr=0x000000([1-9a-f][0-9a-f]|0[1-9a-f])' "$OUT/stack.log" || { echo "FAIL stack overflow not caught by the MPU guard"; cat "$OUT/stack.log"; exit 1; }
echo "ok   stack overflow caught by the MPU guard"

if grep -q "HAPTICSIM_HAVE_PROTOCOL=1" build/fw-qemu/compile_commands.json 2>/dev/null; then
  echo "-- bus smoke test: identity, registers and heartbeat over UART0 in the virtual bus's framing"
  timeout 120 "$PY" firmware/tools/qemu_bus_smoke.py "$QEMU_ELF" --timeout 60
  # Software in the loop through the virtual bus server (needs hapticsim-vbus from the host build; the script
  # says SKIP without it): handshake, arm, patch download, tool pose over the sensor link (UART1), contact and
  # force, bad patch fault, watchdog latch and re-arm; then the lock-step image with exact ticks.
  echo "-- software in the loop: QEMU image <-> virtual bus <-> host driver"
  timeout 150 "$PY" firmware/tools/qemu_sil.py "$QEMU_ELF" --timeout 120
  timeout 150 "$PY" firmware/tools/qemu_sil.py "$QEMU_ELF" --timeout 120 --lockstep
fi

echo "-- image layout checks"
# (The STM32 image runs the fast loop's code from CCM SRAM: --fast checks it is there.)
"$PY" firmware/tools/check_image.py "$STM32_ELF" --flash 0x08000000:0x80000 --ram 0x20000000:0x18000 --vectors 118 \
  --fast 0x10000000:0x8000 --fast-symbol FirmwareApp4tick --fast-symbol PatchContactEngine4step --fast-symbol method600_tick \
  --fast-symbol track_contact
"$PY" firmware/tools/check_image.py "$QEMU_ELF" --flash 0x00000000:0x400000 --ram 0x20000000:0x20000 --vectors 48
# The checker must be able to fail: the STM32 image against the CCM region as "RAM" and a wrong table size.
if "$PY" firmware/tools/check_image.py "$STM32_ELF" --flash 0x08000000:0x80000 --ram 0x10000000:0x8000 \
     --vectors 48 >/dev/null 2>&1; then
  echo "FAIL check_image accepted a wrong layout"; exit 1
fi
# ... and a tick function outside the fast code RAM (the state machine's handler stays in flash).
if "$PY" firmware/tools/check_image.py "$STM32_ELF" --flash 0x08000000:0x80000 --ram 0x20000000:0x18000 \
     --vectors 118 --fast 0x10000000:0x8000 --fast-symbol StateMachine6handle >/dev/null 2>&1; then
  echo "FAIL check_image accepted a tick function outside the fast code RAM"; exit 1
fi
echo "ok   check_image rejects a wrong layout"
for f in hex bin; do
  [[ -s "build/fw-stm32g474/firmware/board/stm32g474/hapticsim_fw_stm32g474.$f" ]] || { echo "FAIL no .$f image"; exit 1; }
done
echo "ok   stm32g474 ELF, HEX and BIN present"

echo "-- firmware report"
"$PY" firmware/tools/fw_report.py --qemu-build build/fw-qemu --stm32-build build/fw-stm32g474 --feature-sizes \
  --components "$COMPONENTS"
