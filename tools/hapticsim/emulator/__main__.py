"""`python -m hapticsim.emulator ...` (see cli.py)."""
import os
import sys

# The patch loop multiplies tiny matrices: BLAS threads would only fight over the two cores.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from hapticsim.emulator.cli import main  # noqa: E402

sys.exit(main())
