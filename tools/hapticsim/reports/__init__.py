"""Reports of the deformation engine: read the CSV/JSON the C++ driver ``hapticsim-physics-report``
writes and turn them into Markdown tables and PNG plots (matplotlib, Agg backend).

Run ``python -m hapticsim.reports --data DIR --out DIR`` (both default to ``build/reports``).
"""
