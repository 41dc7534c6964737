"""Python tooling for the haptic soft-tissue simulator."""

__version__ = "0.1.0"
