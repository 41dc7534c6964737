"""The emulated actuator board: the board side of the CAN protocol around the numpy patch loop.

It consumes decoded host messages (`receive`), runs one fast-loop tick per `tick` call, and queues the
messages a board sends (`take_outbox`). It never touches a bus or a clock itself, which is what makes
lock-step tests exact; link.py puts it on a python-can bus and timebase.py paces it.

Behaviour follows the firmware (firmware/app): the same state machine, latching watchdog, output stage
order, heartbeat, and the protocol's register table, so the host cannot tell the two apart except by the
identity (serial and firmware_version report an emulator) and the loop rate.

Protocol 2.0 choices (protocol/README.md, "Commands"):
  * `command` arm / disarm / clear_fault / step, answered by command_reply. A watchdog expiry latches
    until an explicit `arm`: heartbeats, a new handshake and clear_fault never clear watchdog_expired.
    As in 1.0, a heartbeat `running` arms a board that is idle with nothing latched, `paused`/`stopping`
    disarm, and identity_request clears the other latched faults (fault -> idle).
  * `step` runs only on a lock-step board (DeviceConfig.lockstep): the runner ticks while
    `steps_remaining` > 0 and the reply goes out after the last tick.
  * Home springs: `home_k_s` / `home_k_d` of each patch_node ([0044]). A spring with a == b (the 1.0
    stand-in) is refused with patch_invalid, as the firmware does.
  * Ring node home positions: the `pos` of each ring entry in the download; ring_update deltas are
    displacements from it, the same node_delta encoding as patch_state.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hapticsim.protocol import _spec as P
from hapticsim.protocol import node_stream

from .fast_streams import force_report_frame, patch_state_frame, tool_state_frame
from .patch import Patch, PatchError
from .patch_loop import Combine, LoopConfig, LoopEvent, PatchLoop, Technique
from .registers import RegisterFile
from .safety import HostWatchdog, OutputLimits, OutputStage, WatchdogStatus, commanded_normal
from .state_machine import Event, State, StateMachine, drives_outputs

log = logging.getLogger("hapticsim.emulator")
RX_ERROR_LOGS_PER_S = 5

NO_FACE = 255
# The features this emulator implements (its "build"; DeviceConfig.features may leave some out).
BUILT_IN = (P.FeatureBits.STICKY_NODE | P.FeatureBits.SHRINK_FACE | P.FeatureBits.PUSH_FACE
            | P.FeatureBits.CUTTING | P.FeatureBits.FRICTION)
_COMMAND_OPS = frozenset(int(op) for op in P.CommandOp)


def pack_delta_array(d: npt.NDArray[np.float64]) -> tuple[int, npt.NDArray[np.int64]]:
    """node_stream.pack vectorised (the same bytes; a test pins the equality): block scale chosen so the
    largest component fits 127 LSB, round half away from zero, saturating at +-127 with bit 7 set.
    The all-finite case (every tick) takes one pass less than the general one."""
    finite_all = bool(np.isfinite(d).all())
    x = d if finite_all else np.where(np.isfinite(d), d, 0.0)
    largest = float(np.abs(x).max()) if x.size else 0.0
    shift = 0
    while shift < node_stream.MAX_SHIFT and largest / node_stream.resolution(shift) > 127.49:
        shift += 1
    q = x / node_stream.resolution(shift)
    r = np.trunc(q + np.copysign(0.5, q))  # half away from zero
    over = r.size > 0 and float(np.abs(r).max()) > 127.0
    sat = over or not finite_all
    if over:
        r = np.clip(r, -127, 127)
    return shift | (node_stream.SATURATED if sat else 0), r.astype(np.int64)


def pack_deltas(d: npt.NDArray[np.float64]) -> tuple[int, list[P.NodeDelta]]:
    scale, r = pack_delta_array(d)
    return scale, [P.NodeDelta(d=(int(a), int(b), int(c))) for a, b, c in r]


@dataclass
class DeviceConfig:
    loop_rate_hz: int = 1000
    serial: int = 0xE1A7_0001            # identity: the high half spells "emulator" to the host
    firmware_version: int = 0xE001
    features: int = int(BUILT_IN)
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    cutting_tool: bool = True
    # None: per technique, the combination whose force steps least when the face changes under a sliding
    # tool. Push face uses the barycentric weights (the tool force itself; the 1/3 mean is a third of it);
    # shrink face the 1/3 mean (its barycentric weights step more there). tools/tests/test_emulator_patch_loop.py
    # bounds the steps.
    combine: Combine | None = None
    iterations: int = 1
    max_node_step_m: float = 0.015   # a jerk cannot throw a node across the patch; a hand-over completes in a tick
    # Lock-step board: time advances only by `command step` (tests, bus-clock runs). A real-time board
    # answers step with `unsupported`.
    lockstep: bool = False


@dataclass
class TickResult:
    force: npt.NDArray[np.float32]         # commanded force (N)
    normal_force: float
    in_contact: bool
    events: list[tuple[LoopEvent, int]] = field(default_factory=list)


class Device:
    def __init__(self, config: DeviceConfig | None = None) -> None:
        self.cfg = config or DeviceConfig()
        self.regs = RegisterFile(self.cfg.features)
        self.regs.set_internal("loop_rate", self.cfg.loop_rate_hz)
        self.sm = StateMachine()
        self.tick_count = 0
        self.dt = 1.0 / self.cfg.loop_rate_hz
        self.watchdog = HostWatchdog(self._ms_to_ticks(self.regs["watchdog_timeout"]),
                                     self._ms_to_ticks(self.regs["watchdog_ramp"]))
        self.output = OutputStage(self._limits())
        self.faults = P.FaultBits(0)
        self.faults_reported = P.FaultBits(0)
        self.loop: PatchLoop | None = None
        self.pending: tuple[PatchLoop, npt.NDArray[np.float64], int] | None = None
        self.origin = np.zeros(3)
        self.ring_home = np.zeros((0, 3))
        self.ring_index = np.zeros(0, dtype=np.int64)   # ring entry -> loop node index
        self.board_nodes = 0
        self.patch_id = 0
        self._patch_law = "Hooke springs, net spring force feedback"  # logged when a patch changes it
        self.outbox: list[object] = []
        self.rx_frames = self.tx_frames = self.rx_errors = self.tx_dropped = 0
        self.rx_out_of_spec = 0  # of rx_errors: frames with a field outside its spec `valid` rule, never applied
        self.hb_seq = self.patch_seq = 0
        self.last_host_state: P.HostState | None = None
        self.last_force = np.zeros(3, dtype=np.float32)  # commanded after the safety stage: what the hand feels
        self.last_requested = np.zeros(3)  # the technique's force before the safety stage
        self.last_normal = 0.0  # the technique's normal force (the request's normal component)
        self.last_reason = ""
        self._rx_log_window = -math.inf  # start of the rx-error log's current one-second window (monotonic s)
        self._rx_log_count = self._rx_log_suppressed = 0
        self._rx_log_last = ""
        self.tool_point = np.zeros(3)
        self.steps_remaining = 0                        # ticks still owed to a `command step`
        self._step_reply: tuple[int, int] | None = None  # (op, seq) to answer after the last one
        # Set by the link: byte-exact single-frame encoders for the 1 kHz streams (CAN FD only).
        self.fast_streams = False
        self.sm.handle(Event.BOOT_OK)

    # ---- helpers ----------------------------------------------------------------------------------
    def _ms_to_ticks(self, ms: float) -> int:
        return max(1, int(round(ms * self.cfg.loop_rate_hz / 1000.0)))

    def _limits(self) -> OutputLimits:
        return OutputLimits(float(self.regs["force_limit"]), float(self.regs["slew_limit"]), self.dt)

    def _send(self, msg: object) -> None:
        self.outbox.append(msg)

    def take_outbox(self) -> list[object]:
        out, self.outbox = self.outbox, []
        return out

    @property
    def state(self) -> State:
        return self.sm.state

    def _raise_fault(self, bits: P.FaultBits, detail: int, reason: str) -> None:
        """Latches fault bits, cuts the outputs at once and sends the fault message with the reason logged."""
        self.faults |= bits
        self.last_reason = reason
        log.error("fault %s (detail %d): %s", bits.name, detail, reason)
        if bits & ~P.FAULT_BITS_CLEARED_BY_ARM:
            self.sm.handle(Event.FAULT)
            self.output.trip()
            self.watchdog.disarm()
        self._send(P.Fault(faults=self.faults, raised=bits, state=P.BoardState(int(self.sm.state)),
                           detail=detail & 0xFF, tick=self.tick_count & 0xFFFF))

    # ---- host messages ----------------------------------------------------------------------------
    def rx_error(self, reason: str, kind: str = "") -> None:
        """A frame the decoder or reassembler rejected (`kind`: the CodecError kind): counted, logged, never fatal,
        never applied. An out-of-spec frame (out_of_range) is counted in rx_out_of_spec too; heartbeat_board
        reports every rejection in rx_errors."""
        self.rx_errors += 1
        if kind == "out_of_range":
            self.rx_out_of_spec += 1
        self.last_reason = reason
        # A flood (a babbling node) is counted in full but logged at most RX_ERROR_LOGS_PER_S times a second, the
        # rest as one line saying how many were not logged: the log never grows at the flood's rate.
        now = time.monotonic()
        if now - self._rx_log_window >= 1.0:
            if self._rx_log_suppressed:
                log.warning("rx error: %d more in the last second not logged (the last: %s)",
                            self._rx_log_suppressed, self._rx_log_last)
            self._rx_log_window, self._rx_log_count, self._rx_log_suppressed = now, 0, 0
        if self._rx_log_count < RX_ERROR_LOGS_PER_S:
            self._rx_log_count += 1
            log.warning("rx error: %s", reason)
        else:
            self._rx_log_suppressed += 1
            self._rx_log_last = reason

    def receive(self, msg: object) -> None:
        self.rx_frames += 1
        if isinstance(msg, P.IdentityRequest):
            # A handshake alone does not feed the watchdog (as in firmware/app/bus_endpoint.hpp): a host that
            # only handshakes is not driving the board, so it must not keep an armed output alive.
            self._on_identity(msg)
            return
        if getattr(msg, "DIR", "") == "h2b":
            self.watchdog.feed()  # any other valid host frame does (messages.yaml, heartbeat_host)
        if isinstance(msg, P.HeartbeatHost):
            self._on_heartbeat(msg)
        elif isinstance(msg, P.RegisterRead):
            self._on_register_read(msg)
        elif isinstance(msg, P.RegisterWrite):
            self._on_register_write(msg)
        elif isinstance(msg, P.PatchDownload):
            self._on_patch(msg)
        elif isinstance(msg, P.RingUpdate):
            self._on_ring(msg)
        elif isinstance(msg, P.Command):
            self._on_command(msg)
        elif isinstance(msg, P.TimeSyncRequest):
            self._send(P.TimeSyncReply(host_time=msg.host_time, board_tick=self.tick_count & 0xFFFFFFFF))
        else:
            self.rx_error(f"{type(msg).__name__} is not a host-to-board message")

    def _on_identity(self, msg: P.IdentityRequest) -> None:
        # A new handshake is the host's decision to resume: it clears latched faults as clear_fault does,
        # but never the watchdog latch (that takes an explicit arm).
        self._clear_faults()
        caps = P.CAPACITIES
        self._send(P.Identity(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1],
                              features=P.FeatureBits(self.cfg.features), max_nodes=caps["patch_nodes"],
                              max_springs=caps["patch_springs"], max_faces=caps["patch_faces"],
                              max_ring=caps["patch_ring"], loop_rate=min(self.cfg.loop_rate_hz, 0xFFFF),
                              firmware_version=self.cfg.firmware_version, serial=self.cfg.serial))

    def _on_heartbeat(self, msg: P.HeartbeatHost) -> None:
        st = msg.state
        if st == P.HostState.RUNNING:
            # Implicit arm (protocol 1.0) only of a clean idle board: a latched watchdog_expired survives
            # a disarm to idle and still needs the explicit command.
            if self.sm.state == State.IDLE and not self.faults:
                self._arm()
        elif st in (P.HostState.PAUSED, P.HostState.STOPPING):
            if self.sm.handle(Event.DISARM):
                self.watchdog.disarm()
        self.last_host_state = st

    def _arm(self) -> bool:
        if not self.sm.handle(Event.ARM):
            return False
        self.faults &= ~P.FAULT_BITS_CLEARED_BY_ARM
        self.watchdog.arm()
        if self.loop is not None and self.loop.in_contact:
            self.sm.handle(Event.CONTACT_BEGIN)  # armed while the tool already touches
        return True

    def _clear_faults(self) -> P.CommandStatus:
        """fault -> idle with every latched bit but the arm-only latch (watchdog_expired) cleared; wrong_state when
        not in fault, faults_latched while a bit that needs a reset is latched."""
        if self.sm.state != State.FAULT:
            return P.CommandStatus.WRONG_STATE
        if self.faults & P.FAULT_BITS_NEEDS_RESET:
            return P.CommandStatus.FAULTS_LATCHED
        self.faults &= P.FAULT_BITS_CLEARED_BY_ARM
        self.sm.handle(Event.CLEAR_FAULT)
        self.loop = None
        self.pending = None
        return P.CommandStatus.OK

    def _on_command(self, msg: P.Command) -> None:
        op, seq, st = int(msg.op), int(msg.seq), P.CommandStatus.OK
        spec = P.COMMANDS.get(P.CommandOp(op)) if op in _COMMAND_OPS else None
        if spec is None:
            st = P.CommandStatus.UNKNOWN_COMMAND
        elif spec.event == Event.DISARM:
            if self.sm.handle(Event.DISARM):
                self.watchdog.disarm()
        elif spec.event == Event.ARM:
            if self.faults & ~P.FAULT_BITS_CLEARED_BY_ARM:
                st = P.CommandStatus.FAULTS_LATCHED
            elif not drives_outputs(self.sm.state) and not self._arm():
                st = P.CommandStatus.WRONG_STATE
        elif spec.event == Event.CLEAR_FAULT:
            st = self._clear_faults()
        elif spec.lockstep:
            if not self.cfg.lockstep:
                st = P.CommandStatus.UNSUPPORTED
            elif not 1 <= int(msg.arg) <= 0xFFFF or self._step_reply is not None:
                st = P.CommandStatus.BAD_ARGUMENT
            else:
                self.steps_remaining = int(msg.arg)
                self._step_reply = (op, seq)
                return  # answered after the last tick
        else:
            st = P.CommandStatus.UNSUPPORTED  # an op the spec gives an event this board does not handle
        if st != P.CommandStatus.OK:
            self.last_reason = f"command op {op} seq {seq}: {st.name.lower()} in state {self.sm.state.name.lower()}"
            log.warning("%s", self.last_reason)
        self._command_reply(op, seq, st)

    def _command_reply(self, op: int, seq: int, st: P.CommandStatus) -> None:
        self._send(P.CommandReply(op=op, seq=seq, status=st, state=P.BoardState(int(self.sm.state)),
                                  faults=self.faults, tick=self.tick_count & 0xFFFFFFFF))

    def _on_register_read(self, msg: P.RegisterRead) -> None:
        rid = int(msg.reg)
        status = self.regs.read_status(rid)
        if status != "ok":
            self._send(P.RegisterReply(reg=msg.reg, seq=msg.seq, status=P.RegisterStatus[status.upper()], value=0))
            return
        if self.regs.defs[rid].name == "uptime":
            self.regs.set_internal("uptime", int(self.tick_count * 1000 // self.cfg.loop_rate_hz) & 0xFFFFFFFF)
        self._send(P.RegisterReply(reg=msg.reg, seq=msg.seq, status=P.RegisterStatus.OK, value=self.regs.raw(rid)))

    def _on_register_write(self, msg: P.RegisterWrite) -> None:
        rid = int(msg.reg)
        status, reason = self.regs.write(rid, int(msg.value), self.sm.state)
        if status != "ok":
            log.warning("register write rejected: %s", reason)
            self.last_reason = reason
            current = self.regs.raw(rid) if self.regs.read_status(rid) == "ok" else 0
            self._send(P.RegisterReply(reg=msg.reg, seq=msg.seq, status=P.RegisterStatus[status.upper()],
                                       value=current))
            return
        self._apply_registers()
        self._send(P.RegisterReply(reg=msg.reg, seq=msg.seq, status=P.RegisterStatus.OK, value=self.regs.raw(rid)))

    def _apply_registers(self) -> None:
        self.output.limits = self._limits()
        self.watchdog.configure(self._ms_to_ticks(self.regs["watchdog_timeout"]),
                                self._ms_to_ticks(self.regs["watchdog_ramp"]))
        for lp in (self.loop, self.pending[0] if self.pending else None):
            if lp is not None:
                lp.config = self._loop_config()

    def _loop_config(self) -> LoopConfig:
        tech = Technique(int(self.regs["technique"]))
        combine = self.cfg.combine
        if combine is None:
            combine = Combine.WEIGHTED if tech == Technique.PUSH_FACE else Combine.MEAN
        return LoopConfig(dt=self.dt, technique=tech, combine=combine,
                          iterations=self.cfg.iterations, max_node_step=self.cfg.max_node_step_m,
                          tool_cuts=self.cfg.cutting_tool)

    def _on_patch(self, msg: P.PatchDownload) -> None:
        try:
            patch, ring_home, ring_index = self.patch_from_message(msg)
            loop = PatchLoop(patch, self._loop_config())
        except PatchError as e:
            self._raise_fault(P.FaultBits.PATCH_INVALID, max(e.index, 0), f"patch {msg.patch_id}: {e}")
            return
        except ValueError as e:
            self._raise_fault(P.FaultBits.PATCH_INVALID, 255, f"patch {msg.patch_id}: {e}")
            return
        # Double buffer: the new patch takes over at the next tick boundary, never mid-tick.
        self.pending = (loop, ring_home, ring_index)
        self.origin_pending = np.array(msg.origin, dtype=np.float64)
        self.pending_id = int(msg.patch_id)
        self.pending_nodes = len(msg.nodes)

    def patch_from_message(self, msg: P.PatchDownload) -> tuple[Patch, npt.NDArray[np.float64],
                                                                  npt.NDArray[np.int64]]:
        """Protocol patch -> loop patch. Board nodes first, then the ring entries as fixed nodes."""
        features = int(msg.features)
        if features & ~self.cfg.features:
            raise PatchError("features", -1, hex(features), f"a subset of the built-in features 0x{self.cfg.features:X}")
        n, r = len(msg.nodes), len(msg.ring)
        if n < 1:
            raise PatchError("nodes", -1, 0, "at least one board node")
        pos = np.array([nd.pos for nd in msg.nodes] + [rn.pos for rn in msg.ring], dtype=np.float64).reshape(-1, 3)
        home = np.array([nd.home for nd in msg.nodes] + [rn.pos for rn in msg.ring], dtype=np.float64).reshape(-1, 3)
        masses = np.array([nd.mass for nd in msg.nodes] + [1.0] * r, dtype=np.float64)
        gain_kd = float(self.regs["damping_gain"])
        # [0044]: each node carries its home spring; ring nodes are held, so theirs is irrelevant (0).
        home_ks = np.array([nd.home_k_s for nd in msg.nodes] + [0.0] * r, dtype=np.float64)
        home_kd = np.array([nd.home_k_d for nd in msg.nodes] + [0.0] * r, dtype=np.float64) * gain_kd
        edges, ks, kd, rest = [], [], [], []
        for i, s in enumerate(msg.springs):
            a, b = int(s.a), int(s.b)
            if a >= n:
                raise PatchError("springs", i, (a, b), f"a: a board node index in 0..{n - 1}")
            if b >= n + r:
                raise PatchError("springs", i, (a, b), f"b: a node index < {n} or a ring index < {n + r}")
            if a == b:
                # Protocol 1.0's stand-in for a home spring. Every host sends the node fields (host/app,
                # host_stub), and the firmware refuses it (firmware/app/patch_download.cpp): so does the board.
                raise PatchError("springs", i, (a, b), "a != b (home springs travel in the patch_node's "
                                 "home_k_s / home_k_d since protocol 2.0)")
            edges.append((a, b))
            ks.append(s.k_s)
            kd.append(s.k_d * gain_kd)
            rest.append(s.rest)
        faces = np.array([f.n for f in msg.faces], dtype=np.int64).reshape(-1, 3)
        if faces.size and int(faces.max()) >= n + r:
            bad = int(np.nonzero(faces.max(axis=1) >= n + r)[0][0])
            raise PatchError("faces", bad, tuple(int(v) for v in faces[bad]), f"node indices < {n + r}")
        friction_n = len(faces)
        friction = np.full(friction_n, float(getattr(msg, "friction", 0.0) or 0.0)) \
            if features & P.FeatureBits.FRICTION else np.zeros(0)
        # A cutting patch carries its material's threshold; 0 there means "the board's register value".
        cut, release, keep = 0.0, 1.0, 1.0
        if features & P.FeatureBits.CUTTING:
            cut = float(getattr(msg, "cut_threshold", 0.0) or 0.0) or float(self.regs["cut_threshold"])
            release = 1.0 - 0.01 * int(msg.cut_hysteresis)
            keep = 1.0 - 0.01 * int(msg.cut_give)
        ring = np.zeros(n + r, dtype=bool)
        ring[n:] = True
        patch = Patch(int(msg.patch_id), pos, home, masses, home_ks, home_kd,
                      np.array(edges, dtype=np.int64).reshape(-1, 2), np.array(ks, dtype=np.float64),
                      np.array(kd, dtype=np.float64), np.array(rest, dtype=np.float64), faces,
                      int(msg.contact_face), ring, friction, cut, int(msg.material), release, keep,
                      np.array([int(nd.id) for nd in msg.nodes] + [-1] * r, dtype=np.int64),
                      np.array([int(f.id) for f in msg.faces], dtype=np.int64),
                      float(msg.spring_power), float(msg.return_scale))
        patch.validate(max_nodes=P.CAPACITIES["patch_nodes"] + P.CAPACITIES["patch_ring"],
                       max_springs=P.CAPACITIES["patch_springs"], max_faces=P.CAPACITIES["patch_faces"])
        law = (f"power-law springs p={patch.spring_power:g} ([0130])" if patch.spring_power > 0 else "Hooke springs") + \
            (f", return half-spring feedback x{patch.return_scale:g} (claims 10-12, 40-44)" if patch.return_scale > 0
             else ", net spring force feedback")
        if law != self._patch_law:
            log.info("patch %d: %s", patch.patch_id, law)  # what the patches switch on, when it changes
            self._patch_law = law
        return patch, home[n:].copy(), np.arange(n, n + r, dtype=np.int64)

    def _on_ring(self, msg: P.RingUpdate) -> None:
        if self.loop is None or int(msg.patch_id) != self.patch_id:
            # Stale: the ring of a patch the board no longer runs (it crossed a hand-off). Not an error.
            log.info("ring update for patch %d ignored (running %d)", msg.patch_id, self.patch_id)
            return
        r = len(self.ring_index)
        first, count = int(msg.first_node), len(msg.nodes)
        if first + count > r:
            self._raise_fault(P.FaultBits.PATCH_INVALID, first + count - 1,
                              f"ring_update: entries {first}..{first + count - 1}, the patch has {r} ring nodes")
            return
        d = np.array(node_stream.unpack(int(msg.scale), msg.nodes), dtype=np.float64).reshape(-1, 3)
        idx = self.ring_index[first:first + count]
        self.loop.set_ring(idx, self.ring_home[first:first + count] + d)

    # ---- the fast loop ----------------------------------------------------------------------------
    def tick(self, tool_point: npt.ArrayLike, buttons: int = 0, jaw: float = 0.0) -> TickResult:
        """jaw: the instrument's jaw opening angle (rad, 0 without jaws), reported in the tool state."""
        self.tick_count += 1
        self.tool_point = np.asarray(tool_point, dtype=np.float64)
        if self.pending is not None:
            was = self.loop
            loop, self.ring_home, self.ring_index = self.pending
            if was is not None:
                loop.take_over(was, shift=self.origin - self.origin_pending)
            self.loop, self.pending = loop, None
            self.origin, self.patch_id, self.board_nodes = self.origin_pending, self.pending_id, self.pending_nodes
        if self.watchdog.tick():
            self.sm.handle(Event.WATCHDOG_EXPIRED)
            self._raise_fault(P.FaultBits.WATCHDOG_EXPIRED, 255, "host silent for the watchdog timeout")
        events: list[tuple[LoopEvent, int]] = []
        requested = np.zeros(3)
        fn = 0.0
        in_contact = False
        axis = np.asarray(self.cfg.tool_axis, dtype=np.float64)
        if self.loop is not None and self.sm.state != State.FAULT:
            try:
                out = self.loop.tick(self.tool_point - self.origin, axis)
                requested = out.force * float(self.regs["stiffness_gain"])
                fn = out.normal_force * float(self.regs["stiffness_gain"])
                in_contact = out.in_contact
                events = out.events
            except (ValueError, FloatingPointError) as e:
                self._raise_fault(P.FaultBits.NON_FINITE, 255, f"patch loop: {e}")
            if not (np.all(np.isfinite(requested)) and np.isfinite(fn)):
                self._raise_fault(P.FaultBits.NON_FINITE, 255, "non-finite haptic force")
                requested, fn = np.zeros(3), 0.0
        self._contact_events(events)
        if self.sm.state == State.FAULT:
            self.output.trip()
            force = np.zeros(3, dtype=np.float32)
        else:
            res = self.output.step(requested, self.watchdog.enable if drives_outputs(self.sm.state)
                                   or self.sm.state == State.TIMEOUT or self.sm.state == State.IDLE else 0.0)
            force = res.force
        self.last_force, self.last_requested, self.last_normal = force, requested, fn
        self._streams(buttons, in_contact, jaw)
        if self.steps_remaining > 0:
            self.steps_remaining -= 1
            if self.steps_remaining == 0 and self._step_reply is not None:
                op, seq = self._step_reply
                self._step_reply = None
                self._command_reply(op, seq, P.CommandStatus.OK)
        return TickResult(force, fn, in_contact, events)

    def _contact_events(self, events: list[tuple[LoopEvent, int]]) -> None:
        kinds = {LoopEvent.CONTACT_BEGIN: P.ContactKind.CONTACT_MADE, LoopEvent.FACE_CHANGED: P.ContactKind.FACE_CHANGED,
                 LoopEvent.LEAVING_PATCH: P.ContactKind.LEAVING_PATCH, LoopEvent.CONTACT_LOST: P.ContactKind.CONTACT_LOST}
        cuts = {LoopEvent.CUT_START: P.CutKind.CUT_START, LoopEvent.CUT_STOP: P.CutKind.CUT_STOP,
                LoopEvent.CUT_FACE_TRANSITION: P.CutKind.FACE_TRANSITION}
        for ev, face in events:
            if ev == LoopEvent.CONTACT_BEGIN:
                self.sm.handle(Event.CONTACT_BEGIN)
            elif ev == LoopEvent.CONTACT_LOST:
                self.sm.handle(Event.CONTACT_END)
            if ev in kinds:
                f = NO_FACE if ev in (LoopEvent.CONTACT_LOST, LoopEvent.LEAVING_PATCH) else face
                self._send(P.ContactEvent(kind=kinds[ev], tool=0, patch_id=self.patch_id, face=f,
                                          tick=self.tick_count & 0xFFFFFFFF))
            else:
                if ev == LoopEvent.CUT_START:
                    # [0112] the threshold crossing and the start of the cut happen on the same tick here.
                    self._send(self._cut_msg(P.CutKind.THRESHOLD_CROSSED, face))
                self._send(self._cut_msg(cuts[ev], face))

    def _cut_msg(self, kind: P.CutKind, face: int) -> object:
        flags = P.ToolFlags.IN_CONTACT | (P.ToolFlags.CUTTING if self.loop is not None and self.loop.cutting else 0)
        pt = tuple(float(v) for v in (self.tool_point - self.origin))
        return P.CutEvent(kind=kind, tool=0, patch_id=self.patch_id, face=face & 0xFF, flags=P.ToolFlags(flags),
                          tick=self.tick_count & 0xFFFF, point=pt, force=float(self.last_normal))

    def _due(self, rate_hz: float) -> bool:
        if rate_hz <= 0:
            return False
        period = max(1, int(round(self.cfg.loop_rate_hz / rate_hz)))
        return self.tick_count % period == 0

    def _streams(self, buttons: int, in_contact: bool, jaw: float = 0.0) -> None:
        flags = P.ToolFlags(buttons & 0x0F)
        if in_contact:
            flags |= P.ToolFlags.IN_CONTACT
        if self.loop is not None and self.loop.cutting:
            flags |= P.ToolFlags.CUTTING
        if self._due(self.regs["tool_state_rate"]):
            if self.fast_streams:
                self._send(tool_state_frame(0, int(flags), self.tick_count, self.tool_point, self.cfg.tool_axis, jaw))
            else:
                self._send(P.ToolState(tool=0, flags=flags, tick=self.tick_count & 0xFFFFFFFF,
                                       point=tuple(float(v) for v in self.tool_point),
                                       axis=tuple(float(v) for v in self.cfg.tool_axis), jaw=float(jaw)))
        if self._due(self.regs["force_report_rate"]):
            # What the motors are commanded (the hand feels) and, beside it, what the technique asked for.
            normal = commanded_normal(self.last_force, self.last_requested, self.last_normal)
            if self.fast_streams:
                self._send(force_report_frame(0, int(flags), self.tick_count, self.last_force, normal,
                                              self.last_requested, self.last_normal))
            else:
                self._send(P.ForceReport(tool=0, flags=flags, tick=self.tick_count & 0xFFFF,
                                         force=tuple(float(v) for v in self.last_force), normal=normal,
                                         requested=tuple(float(v) for v in self.last_requested),
                                         requested_normal=float(self.last_normal)))
        if self.loop is not None and self._due(self.regs["patch_state_rate"]):
            self._patch_state()
        if self._due(self.regs["heartbeat_rate"]):
            self._send(P.HeartbeatBoard(state=P.BoardState(int(self.sm.state)), seq=self.hb_seq & 0xFF,
                                        faults=self.faults, uptime=int(self.tick_count * 1000 // self.cfg.loop_rate_hz),
                                        rx_frames=self.rx_frames & 0xFFFF, tx_frames=self.tx_frames & 0xFFFF,
                                        rx_errors=self.rx_errors & 0xFFFF, tx_dropped=self.tx_dropped & 0xFFFF))
            self.hb_seq += 1
            if self.faults and self.sm.state == State.FAULT:
                self._send(P.Fault(faults=self.faults, raised=P.FaultBits(0), state=P.BoardState.FAULT,
                                   detail=255, tick=self.tick_count & 0xFFFF))

    def _patch_state(self) -> None:
        """The deformation stream: board-node displacements from home, block-scaled, sliced <= 19 nodes."""
        assert self.loop is not None
        n = self.board_nodes
        d = self.loop.x[:n] - self.loop.home[:n]
        per = min(int(self.regs["nodes_per_update"]), n)
        # Round-robin when the profile streams fewer nodes per update than the patch has.
        start = (self.patch_seq * per) % n if per < n else 0
        sel = (np.arange(per) + start) % n
        self._send_deltas(d, sel)
        self.patch_seq += 1

    def _send_deltas(self, d: npt.NDArray[np.float64], sel: npt.NDArray[np.int64]) -> None:
        cap = P.CAPACITIES["stream_nodes"]
        i = 0
        while i < len(sel):
            chunk = sel[i:i + cap]
            # Slices carry consecutive indices: split where round-robin wraps.
            if int(chunk[-1]) - int(chunk[0]) != len(chunk) - 1:
                brk = np.nonzero(np.diff(chunk) != 1)[0]
                chunk = chunk[:brk[0] + 1]
            if self.fast_streams:
                scale, q = pack_delta_array(d[chunk])
                self._send(patch_state_frame(self.patch_id, self.patch_seq, self.tick_count, int(chunk[0]),
                                             scale, q))
            else:
                scale, nodes = pack_deltas(d[chunk])
                self._send(P.PatchState(patch_id=self.patch_id & 0xFF, seq=self.patch_seq & 0xFF,
                                        tick=self.tick_count & 0xFFFF, first_node=int(chunk[0]), scale=scale,
                                        nodes=nodes))
            i += len(chunk)

    # ---- status -----------------------------------------------------------------------------------
    def status_line(self) -> str:
        wd = WatchdogStatus(self.watchdog.status).name.lower()
        f = self.last_force
        return (f"t={self.tick_count / self.cfg.loop_rate_hz:8.3f}s {self.sm.state.name.lower():10s} "
                f"wd={wd:8s} patch={self.patch_id:3d} F=({f[0]:+6.2f},{f[1]:+6.2f},{f[2]:+6.2f})N "
                f"Fn={self.last_normal:+6.2f} rx={self.rx_frames} err={self.rx_errors} "
                f"faults=0x{int(self.faults):04X}")
