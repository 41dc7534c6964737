#!/usr/bin/env bash
# The Python virtual-bus tests again, against the AddressSanitizer+UBSan build of the server and the C++ echo node
# (the plain pytest step uses the Release build). A sanitizer report makes the server exit non-zero, which
# VbusServer.stop() turns into a test failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BIN="${HAPTICSIM_VBUS_ASAN_BIN:-$ROOT/build/host-debug/host/vbus/hapticsim-vbus}"
if [[ ! -x "$BIN" ]]; then
  echo "20-vbus: $BIN is not built (cmake --preset host-debug && cmake --build --preset host-debug)" >&2
  exit 1
fi
cd "$ROOT"
HAPTICSIM_VBUS_BIN="$BIN" \
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider tools/tests/test_vbus_*.py
