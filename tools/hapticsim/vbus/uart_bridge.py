"""Bridge between QEMU's serial TCP socket (the firmware's UART0) and one channel of the virtual bus.

QEMU is the TCP server and waits for the bridge before it starts the guest (``server=on`` without ``wait=off``,
so no early byte is lost); the bridge is the client and retries until QEMU listens::

    qemu-system-arm -M mps2-an386 -nographic -nic none -icount shift=0 -semihosting \\
        -serial tcp:127.0.0.1:5555,server=on -kernel firmware.elf &
    python -m hapticsim.vbus.uart_bridge --serial-port 5555 --bus-port 29536 --channel can0

Each UART packet (uart_framing.py, UART_FRAMING.md) becomes one bus frame and each bus frame one packet.
Packets that fail COBS/CRC/length checks are dropped and counted (a real CAN controller would not see them either).

Towards the board the bridge plays the board's CAN acceptance filter (the STM32 image programs the same into FDCAN1):
only the identifiers of host-to-board messages reach the UART. Without it a babbling node floods the 115 kbaud-class
UART with frames the firmware would drop anyway, and the host's frames queue behind them. ``--accept-all`` turns the
filter off (a test that wants the firmware to see foreign identifiers).

The bridge exits (status 0) when QEMU closes the serial socket, which is what a test that owns one QEMU wants; with
``--reconnect`` it waits for the next QEMU on the same port instead (a bench that restarts the image, e.g. after a
fault scenario). Losing the bus server ends it with status 1 and a one-line reason.
"""

from __future__ import annotations

import select
import socket
import sys
import threading
import time
from dataclasses import dataclass

import can

from hapticsim import cliargs
from hapticsim.protocol import MESSAGES
from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.uart_framing import PacketDecoder, encode_packet
from hapticsim.vbus.wire import WireFrame


class BusLost(RuntimeError):
    """The virtual bus server closed the connection or failed: the bridge cannot go on."""


@dataclass
class BridgeStats:
    uart_to_bus: int = 0
    bus_to_uart: int = 0
    filtered: int = 0  # bus frames the acceptance filter kept from the board
    uart_errors: int = 0
    last_uart_error: str = ""


def board_accepted_ids() -> frozenset[int]:
    """Identifiers the board receives: every host-to-board message of the protocol (multi-frame transfers keep the
    message's identifier for every segment)."""
    return frozenset(cls.ID for cls in MESSAGES.values() if cls.DIR == "h2b")


def connect_with_retry(host: str, port: int, timeout: float) -> socket.socket:
    """Connect to a TCP server that may not listen yet (QEMU starting); raise TimeoutError naming it."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            s = socket.create_connection((host, port), timeout=1.0)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            s.settimeout(None)
            return s
        except OSError as exc:
            if time.monotonic() > deadline:
                raise TimeoutError(f"serial socket {host}:{port}: nothing listening after {timeout} s ({exc})") from exc
            time.sleep(0.05)


class UartBridge:
    def __init__(self, serial_port: int, bus_port: int, channel: str = "can0", serial_host: str = "127.0.0.1",
                 bus_host: str = "127.0.0.1", connect_timeout: float = 30.0,
                 accept_ids: frozenset[int] | None = None) -> None:
        self.stats = BridgeStats()
        # None: pass everything; the default filter is the board's (board_accepted_ids()).
        self._accept = accept_ids
        self._decoder = PacketDecoder()
        self._bus = VirtualBusFd(channel=channel, host=bus_host, port=bus_port)
        try:
            self._serial = connect_with_retry(serial_host, serial_port, connect_timeout)
        except BaseException:
            self._bus.shutdown()
            raise
        self._open = True

    def step(self, timeout: float = 0.05) -> bool:
        """Move whatever is waiting in either direction; False once the serial side has closed."""
        if not self._open:
            return False
        ready, _, _ = select.select([self._serial, self._bus.fileno()], [], [], timeout)
        if self._serial in ready:
            data = self._serial.recv(65536)
            if not data:
                self._open = False
                return False
            for wf in self._decoder.feed(data):
                self._bus_send(can.Message(arbitration_id=wf.arbitration_id, data=wf.data,
                                           is_extended_id=wf.is_extended_id, is_fd=wf.is_fd,
                                           bitrate_switch=wf.bitrate_switch,
                                           error_state_indicator=wf.error_state_indicator))
                self.stats.uart_to_bus += 1
            self.stats.uart_errors = self._decoder.errors
            self.stats.last_uart_error = self._decoder.last_error
        if self._bus.fileno() in ready:
            out = bytearray()
            msg = self._bus_recv()
            while msg is not None:
                if self._accept is not None and msg.arbitration_id not in self._accept:
                    self.stats.filtered += 1
                    msg = self._bus_recv()
                    continue
                out += encode_packet(WireFrame(arbitration_id=msg.arbitration_id, data=bytes(msg.data),
                                               is_extended_id=msg.is_extended_id, is_fd=msg.is_fd,
                                               bitrate_switch=msg.bitrate_switch,
                                               error_state_indicator=msg.error_state_indicator))
                self.stats.bus_to_uart += 1
                msg = self._bus_recv()
            if out:
                try:
                    self._serial.sendall(out)
                except OSError:
                    self._open = False
                    return False
        return True

    def _bus_recv(self) -> can.Message | None:
        try:
            return self._bus.recv(0)
        except (can.CanError, OSError) as exc:
            raise BusLost(f"virtual bus: {exc}") from exc

    def _bus_send(self, msg: can.Message) -> None:
        try:
            self._bus.send(msg)
        except (can.CanError, OSError) as exc:
            raise BusLost(f"virtual bus: {exc}") from exc

    @property
    def serial_open(self) -> bool:
        return self._open

    def reconnect_serial(self, host: str, port: int, timeout: float) -> None:
        """After QEMU closed the serial socket: waits for the next QEMU on host:port (TimeoutError after
        `timeout` s). The decoder starts afresh, as the new image's first byte is a resynchronising 0x00."""
        self._serial.close()
        self._serial = connect_with_retry(host, port, timeout)
        self._decoder = PacketDecoder()
        self._open = True

    def run(self, stop: threading.Event | None = None) -> None:
        while (stop is None or not stop.is_set()) and self.step():
            pass

    def close(self) -> None:
        self._open = False
        self._serial.close()
        self._bus.shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.vbus.uart_bridge",
                        description="Bridge QEMU's serial TCP socket to the virtual CAN bus",
                        exit_codes="0 QEMU closed the serial socket, 1 the bus could not be opened or was lost, 2 bad "
                                   "command line, 3 nothing listened on the serial port within --connect-timeout "
                                   "(one line on stderr)")
    port = cliargs.number(1, 65535, integer=True)
    ap.add_argument("--serial-host", default="127.0.0.1", help="QEMU's serial socket host")
    ap.add_argument("--serial-port", type=port, required=True, help="QEMU's -serial tcp:HOST:PORT,server=on port")
    ap.add_argument("--bus-host", default="127.0.0.1", help="the virtual bus host")
    ap.add_argument("--bus-port", type=port, required=True, help="the port hapticsim-vbus printed (VBUS_PORT=)")
    ap.add_argument("--channel", default="can0", help="bus channel")
    ap.add_argument("--connect-timeout", type=cliargs.number(0, 3600, lo_open=True, unit="s"), default=30.0,
                    help="s to wait for QEMU's serial socket to listen")
    ap.add_argument("--reconnect", action="store_true",
                    help="when QEMU closes the serial socket, wait for the next QEMU on the same port (--connect-timeout)")
    ap.add_argument("--accept-all", action="store_true",
                    help="forward every bus frame to the board (default: only host-to-board identifiers)")
    args = ap.parse_args(argv)
    try:
        bridge = UartBridge(args.serial_port, args.bus_port, args.channel, args.serial_host, args.bus_host,
                            args.connect_timeout, accept_ids=None if args.accept_all else board_accepted_ids())
    except can.CanError as exc:
        print(f"uart_bridge: {exc}", file=sys.stderr)
        return 1
    except TimeoutError as exc:
        print(f"uart_bridge: {exc}", file=sys.stderr)
        return 3
    print("BRIDGE_READY", flush=True)
    status = 0
    try:
        while True:
            bridge.run()
            if not args.reconnect:
                break
            print("serial socket closed: waiting for the next QEMU", file=sys.stderr, flush=True)
            bridge.reconnect_serial(args.serial_host, args.serial_port, args.connect_timeout)
            print("BRIDGE_READY", flush=True)
    except KeyboardInterrupt:
        pass
    except BusLost as exc:
        print(f"uart_bridge: {exc}", file=sys.stderr)
        status = 1
    except TimeoutError as exc:
        print(f"uart_bridge: {exc}", file=sys.stderr)
        status = 3
    finally:
        bridge.close()
    print(f"bridge closed: {bridge.stats}", file=sys.stderr)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
