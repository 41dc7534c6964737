#!/usr/bin/env bash
# Protocol checks: generated files are fresh (the spec's outputs and the frame-bit table that protocol_frame_table
# prints from frame_timing.hpp), test vectors are fresh, the profiles fit their bus budget, and a short libFuzzer
# run (clang, ASan+UBSan) of the frame decoder and reassembler finds nothing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
PY="${ROOT}/.venv/bin/python"
FUZZ_SECONDS="${HAPTICSIM_FUZZ_SECONDS:-45}"

echo "[protocol] generated files are fresh"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$PY" protocol/generator/generate.py --out "$tmp/gen"
stale=0
for f in protocol/include/protocol/spec_enums.hpp protocol/include/protocol/spec_board.hpp \
         protocol/include/protocol/spec_registers.hpp \
         protocol/include/protocol/spec_messages.hpp protocol/include/protocol/spec_testing.hpp \
         tools/hapticsim/protocol/_spec.py protocol/generated/hapticsim.dbc protocol/README.md; do
  if ! diff -u "$f" "$tmp/gen/$f" >/dev/null; then
    echo "[protocol] STALE: $f (run: $PY protocol/generator/generate.py)"
    diff -u "$f" "$tmp/gen/$f" | head -20 || true
    stale=1
  fi
done
"$PY" protocol/vectors/make_vectors.py --check || stale=1
# The fuzz build (protocol only) also builds the table tool.
CC=clang CXX=clang++ cmake -G Ninja -S . -B build/fuzz -DHAPTICSIM_FUZZ=ON -DHAPTICSIM_COMPONENTS=protocol \
  -DHAPTICSIM_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build/fuzz --target protocol_frame_table -j "${HAPTICSIM_JOBS:-2}" >/dev/null
build/fuzz/protocol/tools/protocol_frame_table --check protocol/generated/frame_bits.json || stale=1
if [[ $stale -ne 0 ]]; then exit 1; fi

echo "[protocol] bus load of every profile"
"$PY" -m hapticsim.protocol.busload | grep -E "^(fd|classic):"

echo "[protocol] libFuzzer ${FUZZ_SECONDS}s (clang, ASan+UBSan)"
cmake --build build/fuzz --target protocol_fuzz -j "${HAPTICSIM_JOBS:-2}"
"$PY" protocol/fuzz/make_seeds.py "$tmp/seeds"
mkdir -p "$tmp/corpus" "$tmp/artifacts"
# Exit status is non-zero on any crash, leak, sanitizer report or timeout.
build/fuzz/protocol/fuzz/protocol_fuzz -max_total_time="$FUZZ_SECONDS" -max_len=4096 -timeout=10 \
  -artifact_prefix="$tmp/artifacts/" -print_final_stats=1 "$tmp/corpus" "$tmp/seeds" 2>&1 | tail -12
echo "[protocol] ok"
