"""The virtual CAN bus: server launcher, control client, python-can CAN FD plugin and the QEMU UART bridge.

The server itself is C++ (host/vbus, executable ``hapticsim-vbus``); this package starts it, talks to it and
connects QEMU's serial port to it. See host/vbus/README.md for the protocol and the control commands.
"""

from hapticsim.vbus.control import VbusControl, VbusError
from hapticsim.vbus.server_process import VbusServer, find_server_binary

__all__ = ["VbusControl", "VbusError", "VbusServer", "find_server_binary"]
