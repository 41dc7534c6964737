"""``python -m hapticsim.vbus ARGS``: run the C++ server found by find_server_binary() with ARGS."""

from __future__ import annotations

import os
import sys

from hapticsim.vbus.server_process import find_server_binary


def main() -> int:
    binary = find_server_binary()
    if binary is None:
        print("hapticsim-vbus is not built: cmake --preset host && cmake --build --preset host", file=sys.stderr)
        return 2
    os.execv(binary, [str(binary), *sys.argv[1:]])
    return 0  # not reached


if __name__ == "__main__":
    raise SystemExit(main())
