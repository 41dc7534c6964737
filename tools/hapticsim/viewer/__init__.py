"""The browser viewer: a three.js page served locally, a bridge from DDS (or a recording) over a WebSocket,
and the virtual instrument that drives the emulator's hand (see bridge.py and wire.py)."""
