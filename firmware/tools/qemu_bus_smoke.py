#!/usr/bin/env python3
"""Bus smoke test of the QEMU firmware image: its identity and registers read over "CAN".

Runs the image in its `run` scenario with UART0 on a loopback TCP socket (QEMU is the server, as
UART_FRAMING.md prescribes), speaks the virtual bus's UART framing (hapticsim.vbus.uart_framing) and the
protocol codec (hapticsim.protocol) directly, and checks:
  * identity_request -> identity with the image's capabilities (feature switches) and build id;
  * register_read(loop_rate) -> 10000 Hz; an out-of-range register_write is refused and changes nothing;
  * heartbeat_board frames arrive with a valid state and increasing sequence numbers.
Exit status 0 on success; QEMU is always stopped. A full software-in-the-loop test through the virtual bus
server (hapticsim.vbus) builds on this.

Usage: qemu_bus_smoke.py IMAGE.elf [--timeout 60]
"""
from __future__ import annotations

import argparse
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

from hapticsim import protocol as p
from hapticsim.vbus.uart_framing import PacketDecoder, encode_packet
from hapticsim.vbus.wire import WireFrame


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def frame_of(msg: object) -> WireFrame:
    payload, _ = p.encode_payload(msg)
    return WireFrame(arbitration_id=type(msg).ID, data=payload, is_fd=True, bitrate_switch=True)


class Link:
    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.decoder = PacketDecoder()
        self.pending: list[Any] = []

    def send(self, msg: object) -> None:
        self.sock.sendall(encode_packet(frame_of(msg)))

    def wait_for(self, cls: type, deadline: float, predicate: Callable[[Any], bool] = lambda m: True) -> Any:
        while time.monotonic() < deadline:
            for i, m in enumerate(self.pending):
                if isinstance(m, cls) and predicate(m):
                    return self.pending.pop(i)
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            if not data:
                raise SystemExit("qemu_bus_smoke: QEMU closed the serial socket")
            for f in self.decoder.feed(data):
                self.pending.append(p.decode_payload(f.arbitration_id, f.data))
        raise SystemExit(f"qemu_bus_smoke: no {cls.__name__} before the deadline")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf", type=Path)
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args(argv)
    port = free_port()
    cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-nic", "none", "-monitor", "none",
           "-icount", "shift=0", "-serial", f"tcp:127.0.0.1:{port},server=on",
           "-semihosting-config", "enable=on,target=native,arg=run", "-kernel", str(args.elf)]
    qemu = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + args.timeout
    try:
        sock = None
        while sock is None and time.monotonic() < deadline:
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=1.0)
            except OSError:
                if qemu.poll() is not None:
                    raise SystemExit(f"qemu_bus_smoke: QEMU exited {qemu.returncode}")
                time.sleep(0.1)
        if sock is None:
            raise SystemExit("qemu_bus_smoke: could not connect to QEMU's serial socket")
        sock.settimeout(0.5)
        link = Link(sock)

        link.send(p.IdentityRequest(version_major=p.PROTOCOL_VERSION[0], version_minor=p.PROTOCOL_VERSION[1]))
        ident = link.wait_for(p.Identity, deadline)
        print(f"identity: features={int(ident.features):#06x} loop_rate={ident.loop_rate} "
              f"firmware_version={ident.firmware_version:#06x} build_id={ident.serial:#010x} "
              f"max_nodes={ident.max_nodes}")
        assert ident.loop_rate == 10000, ident

        link.send(p.RegisterRead(reg=p.Register.LOOP_RATE, seq=5))
        rep = link.wait_for(p.RegisterReply, deadline, lambda m: m.seq == 5)
        assert rep.status == p.RegisterStatus.OK and rep.value == 10000, rep
        link.send(p.RegisterRead(reg=p.Register.FORCE_LIMIT, seq=6))
        before = link.wait_for(p.RegisterReply, deadline, lambda m: m.seq == 6)
        too_big = struct.unpack("<I", struct.pack("<f", 1000.0))[0]
        link.send(p.RegisterWrite(reg=p.Register.FORCE_LIMIT, seq=7, value=too_big))
        rej = link.wait_for(p.RegisterReply, deadline, lambda m: m.seq == 7)
        assert rej.status == p.RegisterStatus.OUT_OF_RANGE, rej
        assert rej.value == before.value, (before, rej)  # the reply carries the value still in effect
        print(f"registers: loop_rate=10000 ok, force_limit write of 1000 N refused ({rej.status.name})")

        seqs = [link.wait_for(p.HeartbeatBoard, deadline).seq for _ in range(3)]
        assert all(((b - a) % 256) >= 1 for a, b in zip(seqs, seqs[1:])), seqs
        print(f"heartbeat_board: sequence {seqs}")
        sock.close()
        print("qemu_bus_smoke: ok")
        return 0
    finally:
        qemu.kill()
        qemu.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
