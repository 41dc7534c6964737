"""The host side of the bench: a small Python host that speaks the protocol through the generated codec over
any python-can Bus (the virtual bus, or a real interface with --device can).

One I/O thread owns the bus (python-can buses are not meant to be shared between threads): it drains received
frames through the Reassembler, sends what the test queued and keeps the host heartbeat going. The test thread
only queues messages and waits, always with a timeout, on what was received. Every received message is kept
with its wall-clock arrival time; device-time figures come from the tick fields the board puts in its messages.
"""
from __future__ import annotations

import queue
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import can

from hapticsim import protocol as P

T = TypeVar("T")


class HostTimeout(AssertionError):
    """A wait ran out: names what was awaited and for how long (never an endless hang)."""


@dataclass
class Received:
    wall: float          # time.monotonic() on arrival
    msg: Any


def f32_bits(x: float) -> int:
    import struct
    return int(struct.unpack("<I", struct.pack("<f", float(x)))[0])


def bits_f32(b: int) -> float:
    import struct
    return float(struct.unpack("<f", struct.pack("<I", int(b) & 0xFFFFFFFF))[0])


class HostDriver:
    def __init__(self, bus: can.BusABC, profile: str = "fd", heartbeat_hz: float = 50.0) -> None:
        self.bus = bus
        self.profile = profile
        self.fd = profile == "fd"
        self.sender = P.Sender(profile)
        self.reassembler = P.Reassembler(profile)
        self.heartbeat_hz = heartbeat_hz
        # Every wait's timeout (and retry period) is nominal and multiplied by this: a device slower than the
        # wall clock (the QEMU image on a loaded machine, behind its UART bridge) gets proportionally longer.
        # The timeouts only bound a hang; safety figures are asserted in device ticks, never on these.
        self.time_scale = 1.0
        self.heartbeat_state: P.HostState | None = None   # None: heartbeat off (host silent)
        self.lock = threading.Lock()
        self.received: dict[type, list[Received]] = defaultdict(list)
        self.decode_errors: list[str] = []
        self.send_errors = 0
        self.frames_rx = 0
        self.frames_tx = 0
        self.last_tx_wall = 0.0
        self._out: "queue.Queue[tuple[int, bytes]]" = queue.Queue()
        self._stop = threading.Event()
        self._hb_seq = 0
        self._reg_seq = 0
        self._cmd_seq = 0
        self._thread = threading.Thread(target=self._run, name="hil-host-io", daemon=True)
        self._thread.start()

    # ---- I/O thread ---------------------------------------------------------------------------------
    def _run(self) -> None:
        next_hb = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if self.heartbeat_state is not None and now >= next_hb:
                self._queue_msg(P.HeartbeatHost(state=self.heartbeat_state, seq=self._hb_seq & 0xFF))
                self._hb_seq += 1
                next_hb = now + 1.0 / self.heartbeat_hz
            while True:
                try:
                    can_id, data = self._out.get_nowait()
                except queue.Empty:
                    break
                try:
                    self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False,
                                              is_fd=self.fd, bitrate_switch=self.fd))
                    self.frames_tx += 1
                    self.last_tx_wall = time.monotonic()
                except can.CanError:
                    self.send_errors += 1
            try:
                m = self.bus.recv(timeout=0.002)
            except can.CanError:
                self.decode_errors.append("bus receive failed")
                time.sleep(0.01)
                continue
            while m is not None:
                self._on_frame(m)
                try:
                    m = self.bus.recv(timeout=0.0)
                except can.CanError:
                    m = None

    def _on_frame(self, m: can.Message) -> None:
        self.frames_rx += 1
        cls = P.MESSAGES.get(m.arbitration_id)
        if cls is not None and cls.DIR != "b2h":
            return  # another host's traffic
        try:
            msg = self.reassembler.feed(m.arbitration_id, bytes(m.data), time.monotonic())
        except P.CodecError as e:
            with self.lock:
                if len(self.decode_errors) < 10000:
                    self.decode_errors.append(f"0x{m.arbitration_id:03X}: {e}")
            return
        if msg is not None:
            with self.lock:
                self.received[type(msg)].append(Received(time.monotonic(), msg))

    def _queue_msg(self, msg: Any) -> None:
        for can_id, data in self.sender.encode(msg):
            self._out.put((can_id, bytes(data)))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    # ---- queries ------------------------------------------------------------------------------------
    def all(self, cls: type[T], since: float = 0.0) -> list[T]:
        with self.lock:
            return [r.msg for r in self.received.get(cls, []) if r.wall >= since]

    def timed(self, cls: type, since: float = 0.0) -> list[Received]:
        with self.lock:
            return [r for r in self.received.get(cls, []) if r.wall >= since]

    def last(self, cls: type[T]) -> T | None:
        with self.lock:
            lst = self.received.get(cls)
            return lst[-1].msg if lst else None

    def clear(self) -> None:
        with self.lock:
            self.received.clear()
            self.decode_errors.clear()

    def wait_for(self, cls: type[T], pred: Callable[[T], bool] = lambda _m: True, timeout: float = 3.0,
                 since: float | None = None, what: str = "") -> T:
        """The first `cls` message received after `since` (default: now) that satisfies `pred`."""
        t0 = time.monotonic() if since is None else since
        timeout *= self.time_scale
        deadline = time.monotonic() + timeout
        while True:
            for m in self.all(cls, t0):
                if pred(m):
                    return m
            if time.monotonic() > deadline:
                raise HostTimeout(f"host: no {cls.__name__} {what} within {timeout:.1f} s ({self.link_summary()})")
            time.sleep(0.005)

    def wait_until(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        timeout *= self.time_scale
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise HostTimeout(f"host: {what} not reached within {timeout:.1f} s ({self.link_summary()})")
            time.sleep(0.005)

    def link_summary(self) -> str:
        """What the link looked like when a wait ran out: enough to tell a dead board from a slow one."""
        now = time.monotonic()
        with self.lock:
            hb = self.received.get(P.HeartbeatBoard)
            last_hb = hb[-1] if hb else None
        board = "no board heartbeat yet" if last_hb is None else (
            f"last board heartbeat {now - last_hb.wall:.2f} s ago, state {last_hb.msg.state!r}, "
            f"faults {last_hb.msg.faults!r}")
        return (f"received {self.frames_rx} frames, sent {self.frames_tx}, {len(self.decode_errors)} decode errors, "
                f"{self.send_errors} send errors, queued {self._out.qsize()}; {board}; time scale {self.time_scale:g}")

    def board_state(self) -> P.BoardState | None:
        hb = self.last(P.HeartbeatBoard)
        return None if hb is None else hb.state

    # ---- host actions (each retried: a lost frame must not stall the host, it resynchronises) ---------
    def send(self, msg: Any) -> None:
        self._queue_msg(msg)

    def send_raw(self, can_id: int, data: bytes) -> None:
        self._out.put((can_id, data))

    def start_heartbeat(self, state: P.HostState = P.HostState.RUNNING) -> None:
        self.heartbeat_state = state

    def stop_heartbeat(self) -> None:
        self.heartbeat_state = None

    def _deadline(self, timeout: float) -> float:
        return time.monotonic() + timeout * self.time_scale

    def handshake(self, timeout: float = 5.0, retry: float = 0.25) -> P.Identity:
        deadline = self._deadline(timeout)
        while True:
            t0 = time.monotonic()
            self.send(P.IdentityRequest(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1]))
            try:
                return self.wait_for(P.Identity, timeout=self._try_wait(retry, deadline, t0), since=t0)
            except HostTimeout:
                if time.monotonic() > deadline:
                    raise HostTimeout(f"host: no identity reply to identity_request within "
                                      f"{timeout * self.time_scale:.1f} s ({self.link_summary()})") from None

    def _register(self, msg_fn: Callable[[int], Any], reg: P.Register, timeout: float, retry: float) -> P.RegisterReply:
        deadline = self._deadline(timeout)
        # A reply to any of this call's tries counts: a board slower than `retry` (QEMU under load, behind its
        # UART bridge) answers an earlier try after the next one was sent.
        seqs: set[int] = set()
        t_first = time.monotonic()
        while True:
            self._reg_seq = (self._reg_seq + 1) & 0xFF
            seq = self._reg_seq
            seqs.add(seq)
            t0 = time.monotonic()
            self.send(msg_fn(seq))
            try:
                return self.wait_for(P.RegisterReply, lambda r: r.seq in seqs and int(r.reg) == int(reg),
                                     timeout=self._try_wait(retry, deadline, t0), since=t_first)
            except HostTimeout:
                if time.monotonic() > deadline:
                    raise HostTimeout(f"host: no register_reply for {reg.name} within "
                                      f"{timeout * self.time_scale:.1f} s ({self.link_summary()})") from None

    def read_register(self, reg: P.Register, timeout: float = 3.0, retry: float = 0.3) -> P.RegisterReply:
        return self._register(lambda s: P.RegisterRead(reg=reg, seq=s), reg, timeout, retry)

    def write_register(self, reg: P.Register, value: float | int, timeout: float = 3.0,
                       retry: float = 0.3) -> P.RegisterReply:
        raw = f32_bits(float(value)) if P.REGISTERS[int(reg)][1] == "f32" else int(value)
        return self._register(lambda s: P.RegisterWrite(reg=reg, seq=s, value=raw), reg, timeout, retry)

    def command(self, op: int, arg: int = 0, timeout: float = 3.0, retry: float = 0.3) -> Any:
        """An explicit command (arm, disarm, clear_fault), retried until its command_reply arrives."""
        deadline = self._deadline(timeout)
        seqs: set[int] = set()      # as in _register: a late reply to an earlier try counts
        t_first = time.monotonic()
        while True:
            self._cmd_seq = (self._cmd_seq + 1) & 0xFF
            seq = self._cmd_seq
            seqs.add(seq)
            t0 = time.monotonic()
            self.send(P.Command(op=int(op), seq=seq, arg=int(arg)))
            try:
                return self.wait_for(P.CommandReply, lambda r: r.seq in seqs and int(r.op) == int(op),
                                     timeout=self._try_wait(retry, deadline, t0), since=t_first)
            except HostTimeout:
                if time.monotonic() > deadline:
                    raise HostTimeout(f"host: no command_reply for op {int(op)} within "
                                      f"{timeout * self.time_scale:.1f} s ({self.link_summary()})") from None

    def download(self, msg: P.PatchDownload, timeout: float = 5.0, retry: float = 0.5) -> None:
        """Sends the patch until the board streams patch_state for it (the board's acknowledgement)."""
        deadline = self._deadline(timeout)
        while True:
            t0 = time.monotonic()
            self.send(msg)
            try:
                self.wait_for(P.PatchState, lambda s: s.patch_id == msg.patch_id,
                              timeout=self._try_wait(retry, deadline, t0), since=t0)
                return
            except HostTimeout:
                if time.monotonic() > deadline:
                    raise HostTimeout(f"host: board never streamed patch_state for patch {msg.patch_id} "
                                      f"within {timeout * self.time_scale:.1f} s ({self.link_summary()})") from None

    def _try_wait(self, retry: float, deadline: float, t0: float) -> float:
        """The nominal wait of one try (wait_for scales it): the retry period, cut to what is left."""
        return min(retry, max((deadline - t0) / self.time_scale, 0.01))

    def time_sync(self, timeout: float = 1.0) -> tuple[float, int] | None:
        """One round trip: (round-trip wall seconds, board tick) or None when the reply was lost."""
        t0 = time.monotonic()
        stamp = int(t0 * 1e6) & 0xFFFFFFFF
        self.send(P.TimeSyncRequest(host_time=stamp))
        try:
            r = self.wait_for(P.TimeSyncReply, lambda m: m.host_time == stamp, timeout=timeout, since=t0)
        except HostTimeout:
            return None
        return time.monotonic() - t0, int(r.board_tick)
