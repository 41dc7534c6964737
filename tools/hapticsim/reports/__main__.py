"""python -m hapticsim.reports [--data DIR] [--out DIR] [--only error|stability|extreme]"""

from __future__ import annotations

import sys
from pathlib import Path

from hapticsim import cliargs
from . import error_runtime, extreme_cases, stability_map
from .common import ReportInputError


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.reports", description=__doc__)
    ap.add_argument("--data", type=Path, default=Path("build/reports"), help="folder with the C++ driver's CSV/JSON")
    ap.add_argument("--out", type=Path, default=None, help="folder for Markdown + PNG (default: --data)")
    ap.add_argument("--only", choices=("error", "stability", "extreme"), default=None)
    args = ap.parse_args(argv)
    out: Path = args.out or args.data
    jobs = {"error": error_runtime.write, "stability": stability_map.write, "extreme": extreme_cases.write}
    try:
        for name, fn in jobs.items():
            if args.only in (None, name):
                print(fn(args.data, out))
    except ReportInputError as e:
        print(f"hapticsim.reports: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
