"""Loopback by default: every socket the project's processes bind during a demo run (the host with --dds, the
virtual bus server, the emulator, the DDS recorder) has a loopback local address, read from /proc/net/{tcp,tcp6,
udp,udp6} for the sockets each process holds.

The one exception is named in host/dds/README.md: Cyclone DDS 0.10 binds a participant's two unicast receive
sockets (discovery and user data) to the wildcard address whatever its configuration says (its NetworkInterface
selects the address it sends from and advertises, which is 127.0.0.1 here). Those are allowed, and only on their
ports (the DDSI port mapping of the run's domain); the sending socket must still be 127.0.0.1."""

from __future__ import annotations

import ipaddress
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import pytest

from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.vbus.server_process import find_server_binary

pytestmark = [
    pytest.mark.skipif(not Path("/proc/net/udp").is_file(), reason="no /proc/net"),
    pytest.mark.skipif(find_host_binary() is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(180),
]

# DDSI port mapping (DDSI-RTPS 9.6.1.1, Cyclone's defaults): unicast discovery PB + DG*domain + d1 + PG*index,
# unicast user data the same with d3; participant indices 0..MaxAutoParticipantIndex of the loopback config.
PB, DG, PG, D1, D3 = 7400, 250, 2, 10, 11
MAX_PARTICIPANT_INDEX = 30
TCP_LISTEN = "0A"


class Sock(NamedTuple):
    proto: str
    addr: str
    port: int
    state: str
    comm: str


def dds_unicast_ports(domain: int) -> set[int]:
    base = PB + DG * domain
    return {base + d + PG * i for i in range(MAX_PARTICIPANT_INDEX + 1) for d in (D1, D3)}


def _address(hex_addr: str) -> str:
    raw = bytes.fromhex(hex_addr)
    if len(raw) == 4:
        return str(ipaddress.IPv4Address(raw[::-1]))
    # IPv6: four 32-bit words, each in host (little-endian) order.
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
    return str(ipaddress.IPv6Address(words))


def is_loopback(addr: str) -> bool:
    ip = ipaddress.ip_address(addr)
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    return ip.is_loopback


def _descendants(root: int) -> set[int]:
    parent: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            parent[int(d)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, grew = {root}, True
    while grew:
        more = {p for p, pp in parent.items() if pp in tree} - tree
        tree |= more
        grew = bool(more)
    return tree


def sockets_of(pids: set[int]) -> set[Sock]:
    """The bound TCP/UDP sockets (local port != 0) the processes hold."""
    owner: dict[str, str] = {}
    for pid in pids:
        try:
            comm = Path(f"/proc/{pid}/comm").read_text().strip()
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                owner[target[8:-1]] = comm
    out: set[Sock] = set()
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        for line in Path(f"/proc/net/{proto}").read_text().splitlines()[1:]:
            f = line.split()
            if f[9] not in owner:
                continue
            hex_addr, hex_port = f[1].split(":")
            port = int(hex_port, 16)
            if port != 0:
                out.add(Sock(proto, _address(hex_addr), port, f[3], owner[f[9]]))
    return out


def test_address_decoding() -> None:
    assert _address("0100007F") == "127.0.0.1" and _address("00000000") == "0.0.0.0"
    assert _address("00000000000000000000000001000000") == "::1"
    mapped = ipaddress.IPv6Address(_address("0000000000000000FFFF00000100007F"))
    assert mapped.ipv4_mapped == ipaddress.IPv4Address("127.0.0.1")
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("::ffff:127.0.0.1")
    assert not is_loopback("0.0.0.0") and not is_loopback("::") and not is_loopback("192.168.1.2")


def test_a_demo_run_binds_only_loopback(tmp_path: Path) -> None:
    domain = 170 + os.getpid() % 20
    p = subprocess.Popen([sys.executable, "-m", "hapticsim.demo", "--seconds", "3", "--out", str(tmp_path),
                          "--dds-domain", str(domain), "--quiet"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    seen: set[Sock] = set()
    try:
        deadline = time.monotonic() + 150
        while p.poll() is None and time.monotonic() < deadline:
            seen |= sockets_of(_descendants(p.pid))
            time.sleep(0.2)
    finally:
        if p.poll() is None:
            p.kill()
        out, _ = p.communicate(timeout=60)
    assert p.returncode == 0, out
    allowed = dds_unicast_ports(domain)
    dds_any = {s for s in seen if s.proto.startswith("udp") and not is_loopback(s.addr) and s.port in allowed
               and ipaddress.ip_address(s.addr).is_unspecified}
    exposed = sorted(s for s in seen - dds_any if not is_loopback(s.addr))
    assert not exposed, f"sockets on non-loopback addresses: {exposed}"
    # The run did what the test claims to watch: the bus listened, both DDS participants (host and recorder) had
    # their receive sockets, and DDS sent from loopback.
    assert any(s.proto.startswith("tcp") and s.state == TCP_LISTEN for s in seen), seen
    assert {s.comm for s in dds_any} >= {"hapticsim"}, seen
    assert len({(s.comm, s.port) for s in dds_any}) >= 4, seen
    assert any(s.proto == "udp" and s.addr == "127.0.0.1" and s.port not in allowed for s in seen), seen
