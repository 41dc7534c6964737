"""Soak benchmark: the demo's host, emulator and virtual bus for many minutes with the bus's fault injection on.

    python -m hapticsim.soak --minutes 30 [--out build/soak]

See hapticsim.soak.runner for what runs and hapticsim.soak.report for what is measured and when a series is flat.
"""
