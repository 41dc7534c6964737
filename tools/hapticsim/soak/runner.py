"""Runs the soak: the demo's parts on one virtual bus with the bus's fault injection on, sampled over time.

Starts the virtual bus (hapticsim-vbus), the host (hapticsim, --progress and --summary-json) on the demo's scene
and the device emulator, whose hand this program drives over the emulator's live-hand socket (loopback UDP): the
demo's scenario once (an incision on a cutting scene), then its press-and-slide over and over, so the run is
the demo's traffic for as long as asked without the mesh being cut further every cycle. Once the board streams,
the faults go on through the bus's control interface: frame loss, CRC corruption (retransmitted, as real
controllers do), duplicates, delivery delay with jitter, and a babbling node on an identifier nobody uses.

A listening node on the bus measures, from the frames' bus times, the latency from the board's last patch_state to
the host's next ring_update (what the host's own latency figure measures), and checks every force_report: the
commanded force finite and within the board's force limit. Every --sample-s seconds it records the host's, the
emulator's and the bus's resident memory (/proc), those latencies' percentiles over the window, and the counters of
the host (its progress line), the emulator (its status line), the bus (vbus_stats) and the listener. At the end
the host is stopped with SIGINT (it writes its summary) and build/soak/ gets report.md, soak.png and samples.json.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import can

from hapticsim import cliargs
from hapticsim import protocol as P
from hapticsim.demo.orchestrator import Child, find_host_binary, free_udp_port, scene_cuts
from hapticsim.emulator.scenarios import make_scenario
from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer, repo_root

from .report import Sample, markdown, plot, verdicts

CHANNEL = "can0"
BABBLE_ID = 0x7F0  # no message of the protocol uses it
PROGRESS = re.compile(r"patches=(\d+) handoffs=(\d+) states=(\d+) rings=(\d+) cuts=(\d+) F=\(([^)]*)\)N")
EMU_STATUS = re.compile(r"rx=(\d+) err=(\d+) faults=0x([0-9A-Fa-f]+)")
FORCE_LIMIT_N = float(P.REGISTERS[int(P.Register.FORCE_LIMIT)][5])  # the board's default, never rewritten here


class Proc(Child):
    """A demo child whose lines (split on newlines and on the emulator status line's carriage returns) go to a
    callback that says whether to log them; only the last lines are kept, so a long run does not grow here."""

    def __init__(self, args: list[str], log: Path, on_line: Callable[[str], bool]) -> None:
        self.on_line = on_line
        self.tail: deque[str] = deque(maxlen=200)
        super().__init__(log.stem, args, log)

    def _pump(self, prefix: str | None, flt: str | None) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:  # text mode: universal newlines, a carriage return ends a line too
            line = raw.strip()
            if line and self.on_line(line):
                self.tail.append(line)
                self._log.write(line + "\n")
                self._log.flush()

    def rss_kib(self) -> float:
        return rss_of(self.proc.pid)


def rss_of(pid: int) -> float:
    """Resident memory (KiB) of a running process; NaN once it is gone."""
    try:
        for ln in Path(f"/proc/{pid}/status").read_text().splitlines():
            if ln.startswith("VmRSS:"):
                return float(ln.split()[1])
    except OSError:
        pass
    return math.nan


class Listener:
    """A node that watches the bus: state -> ring latency from bus times, and every force_report checked."""

    def __init__(self, port: int) -> None:
        self.bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=port, channel=CHANNEL)
        self.lock = threading.Lock()
        self.latencies_ms: list[float] = []
        self.window_peak_n = 0.0
        self.counters = {"listener_force_reports": 0.0, "listener_patch_states": 0.0, "listener_ring_frames": 0.0,
                         "listener_nonfinite_forces": 0.0, "listener_over_limit": 0.0, "listener_undecodable": 0.0}
        self.streaming = threading.Event()
        self._stop = threading.Event()
        self._last_state = -1.0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.bus.recv(timeout=0.1)
            except can.CanError:
                continue
            if m is None:
                continue
            with self.lock:
                self._frame(m)

    def _frame(self, m: can.Message) -> None:
        c = self.counters
        if m.arbitration_id == P.PatchState.ID:
            c["listener_patch_states"] += 1
            self._last_state = m.timestamp
            self.streaming.set()
        elif m.arbitration_id == P.RingUpdate.ID:
            c["listener_ring_frames"] += 1
            if self._last_state > 0:
                self.latencies_ms.append((m.timestamp - self._last_state) * 1e3)
                self._last_state = -1.0  # one figure per state, as the host counts it
        elif m.arbitration_id == P.ForceReport.ID:
            try:
                fr = P.decode_frame(m.arbitration_id, bytes(m.data))
            except Exception:  # noqa: BLE001 - a frame the codec refuses is counted, never fatal
                c["listener_undecodable"] += 1
                return
            c["listener_force_reports"] += 1
            f = [float(x) for x in fr.force]
            if not all(math.isfinite(x) for x in [*f, float(fr.normal)]):
                c["listener_nonfinite_forces"] += 1
                return
            mag = math.sqrt(sum(x * x for x in f))
            self.window_peak_n = max(self.window_peak_n, mag)
            if mag > FORCE_LIMIT_N * (1 + 1e-3):
                c["listener_over_limit"] += 1

    def take(self) -> tuple[list[float], float, dict[str, float]]:
        with self.lock:
            lat, self.latencies_ms = self.latencies_ms, []
            peak, self.window_peak_n = self.window_peak_n, 0.0
            return lat, peak, dict(self.counters)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.bus.shutdown()


class HandDriver:
    """Sends the hand's targets to the emulator's live-hand socket: the first scenario once, then the cycle one
    over and over, each from 10 mm above the contact point (the emulator bounds the hand's speed between them)."""

    def __init__(self, port: int, point: list[float], first: str, cycle: str, rate_hz: float = 100.0) -> None:
        self.port, self.point, self.first, self.cycle = port, point, first, cycle
        self.period = 1.0 / rate_hz
        self.cycles = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            name = self.first
            while not self._stop.is_set():
                traj = make_scenario(name, self.point)
                t0 = time.monotonic()
                while not self._stop.is_set():
                    t = time.monotonic() - t0
                    if t > traj.end_time + 0.5:
                        break
                    p = traj.position(min(t, traj.end_time))
                    s.sendto(json.dumps({"p": [float(x) for x in p]}).encode(), ("127.0.0.1", self.port))
                    self._stop.wait(self.period)
                self.cycles += 1
                name = self.cycle

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


def percentile(v: list[float], q: float) -> float:
    if not v:
        return math.nan
    s = sorted(v)
    return s[min(len(s) - 1, max(0, int(math.ceil(q / 100.0 * len(s))) - 1))]


CAUSES = {"rehandshakes_fault": "after a board fault", "rehandshakes_reidentified": "after a re-identification",
          "rehandshakes_reconnect": "after a reconnect", "rehandshakes_silent": "after a silent board"}


def handshakes_explained(summary: dict[str, object]) -> bool:
    """Every handshake after the first has a cause the host's summary names."""
    n = int(summary.get("handshakes", 0))  # type: ignore[call-overload]
    return n == 0 or sum(int(summary.get(k, 0)) for k in CAUSES) == n - 1  # type: ignore[call-overload]


def handshake_causes(summary: dict[str, object]) -> str:
    """The report's line: the handshakes after the first by cause, the fault bits by name."""
    bits = int(summary.get("rehandshake_fault_bits", 0))  # type: ignore[call-overload]
    names = ", ".join(f.name.lower() for f in P.FaultBits if f.value and bits & f.value) or "none"
    n = int(summary.get("handshakes", 0))  # type: ignore[call-overload]
    parts = ", ".join(f"{int(summary.get(k, 0))} {v}" for k, v in CAUSES.items())  # type: ignore[call-overload]
    return (f"Handshakes: {n}, the first and {parts} (fault bits: {names}); "
            f"{int(summary.get('identity_repeats', 0))} repeated identities ignored; "  # type: ignore[call-overload]
            f"every handshake after the first has a cause: {'yes' if handshakes_explained(summary) else '**no**'}.")


def build_parser() -> argparse.ArgumentParser:
    doc = __doc__ or ""
    ap = cliargs.Parser(prog="hapticsim.soak", description=doc.split("\n\n")[0], epilog=doc.split("\n\n", 1)[1],
                        exit_codes="0 the soak ran and every series is flat, 1 a part failed or a series is not "
                                   "flat (the report says which), 2 bad command line or a part not built")
    ap.add_argument("--minutes", type=cliargs.number(0, 24 * 60, lo_open=True, unit="min"), default=30.0,
                    help="length of the faulted run (min), default 30")
    ap.add_argument("--sample-s", type=cliargs.number(1, 3600, unit="s"), default=60.0,
                    help="seconds between samples, default 60")
    ap.add_argument("--warmup", type=cliargs.number(0, 1000, integer=True), default=1,
                    help="samples the verdicts leave out at the start, default 1")
    ap.add_argument("--scene", type=Path, default=None, help="scene file (default host/scenes/default.toml)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default build/soak)")
    ap.add_argument("--drop", type=cliargs.number(0, 1, unit="probability"), default=0.001,
                    help="probability a frame is lost, default 0.001")
    ap.add_argument("--corrupt", type=cliargs.number(0, 1, unit="probability"), default=0.002,
                    help="probability a frame fails its CRC (retransmitted), default 0.002")
    ap.add_argument("--duplicate", type=cliargs.number(0, 1, unit="probability"), default=0.002,
                    help="probability a frame is delivered twice, default 0.002")
    ap.add_argument("--delay-us", type=cliargs.number(0, 1e6, integer=True, unit="us"), default=200,
                    help="added delivery delay (us), default 200")
    ap.add_argument("--jitter-us", type=cliargs.number(0, 1e6, integer=True, unit="us"), default=300,
                    help="uniform extra delay 0..J (us), default 300")
    ap.add_argument("--babble-period-us", type=cliargs.number(0, 1e6, integer=True, unit="us"), default=2000,
                    help="the babbling node's period (us; 0 back to back, which fills the idle bus), default 2000")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    root = repo_root()
    scene = (args.scene or root / "host" / "scenes" / "default.toml").resolve()
    if not scene.is_file():
        print(f"hapticsim.soak: --scene {scene}: no such file", file=sys.stderr)
        return 2
    host_bin = find_host_binary()
    if host_bin is None:
        print("hapticsim.soak: the hapticsim host is not built: cmake --build --preset host", file=sys.stderr)
        return 2
    out = (args.out or root / "build" / "soak").resolve()
    out.mkdir(parents=True, exist_ok=True)
    contact = subprocess.run([str(host_bin), "--scene", str(scene), "--suggest-contact"], capture_output=True,
                             text=True, timeout=60)
    if contact.returncode != 0:
        print(f"hapticsim.soak: {contact.stderr.strip()}", file=sys.stderr)
        return 2
    point_text = contact.stdout.strip()
    point = [float(v) for v in point_text.split(",")]
    first = "cut" if scene_cuts(scene) else "press-slide"
    seconds = args.minutes * 60.0
    summary_path = out / "summary.json"
    summary_path.unlink(missing_ok=True)

    host_state: dict[str, float] = {}
    emu_state: dict[str, float] = {}

    def on_host(line: str) -> bool:
        m = PROGRESS.search(line)
        if m is None:
            return True
        for k, g in zip(("host_patches", "host_handoffs", "host_states", "host_rings", "host_cuts"), m.groups()):
            host_state[k] = float(g)
        f = [float(x) for x in m.group(6).split(",")]
        host_state["peak"] = max(host_state.get("peak", 0.0), math.sqrt(sum(x * x for x in f)))
        return True

    def on_emu(line: str) -> bool:
        m = EMU_STATUS.search(line)
        if m is None:
            return True
        emu_state["emulator_rx_frames"], emu_state["emulator_rx_errors"] = float(m.group(1)), float(m.group(2))
        return False  # status lines are not logged

    stopping = False

    def on_signal(_sig: int, _frm: object) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    samples: list[Sample] = []
    failures: list[str] = []
    parts: list[Proc] = []
    listener: Listener | None = None
    hand: HandDriver | None = None
    with VbusServer(channels=(CHANNEL,)) as vbus:
        vbus_pid = vbus._proc.pid if vbus._proc is not None else -1  # noqa: SLF001 - its memory is sampled
        url = f"socketcand://127.0.0.1:{vbus.port}/{CHANNEL}"
        print(f"soak: {args.minutes:g} min on {scene.name} at {point_text}, bus 127.0.0.1:{vbus.port}, "
              f"output in {out}", flush=True)
        host = Proc([str(host_bin), "--scene", str(scene), "--bus", url, "--seconds", f"{seconds + 120:g}",
                     "--handshake-timeout", "20", "--summary-json", str(summary_path), "--progress"],
                    out / "host.log", on_host)
        parts.append(host)
        hand_port = free_udp_port()
        emu = Proc([sys.executable, "-m", "hapticsim.emulator", "--bus", url, "--scenario", first,
                    f"--contact-point={point_text}", "--duration", f"{seconds + 120:g}", "--live-hand",
                    str(hand_port), "--live-wait"], out / "emulator.log", on_emu)
        parts.append(emu)
        listener = Listener(vbus.port)
        ctl = VbusControl(port=vbus.port)
        try:
            hand = HandDriver(hand_port, point, first, "press-slide")
            if not listener.streaming.wait(60.0):
                failures.append("the board never streamed patch_state within 60 s")
            ctl.fault(CHANNEL, "drop", p=args.drop)
            ctl.fault(CHANNEL, "corrupt", p=args.corrupt, retransmit=1)
            ctl.fault(CHANNEL, "duplicate", p=args.duplicate)
            ctl.fault(CHANNEL, "delay", us=args.delay_us, jitter_us=args.jitter_us)
            ctl.babble(CHANNEL, BABBLE_ID, length=8, period_us=args.babble_period_us)
            ctl.reset_stats(CHANNEL)
            listener.take()
            t0 = time.monotonic()
            next_at = t0 + args.sample_s
            while not stopping:
                if host.proc.poll() is not None or emu.proc.poll() is not None:
                    failures.append("the host" if host.proc.poll() is not None else "the emulator")
                    failures[-1] += " exited during the run"
                    break
                now = time.monotonic()
                if now < next_at:
                    time.sleep(min(0.2, next_at - now))
                    continue
                lat, peak, lc = listener.take()
                st = ctl.stats(CHANNEL)
                s = Sample(round(now - t0, 1))
                s.levels = {"host_rss_kib": host.rss_kib(), "emulator_rss_kib": emu.rss_kib(),
                            "vbus_rss_kib": rss_of(vbus_pid),
                            "latency_p50_ms": percentile(lat, 50), "latency_p99_ms": percentile(lat, 99),
                            "latency_max_ms": max(lat) if lat else math.nan,
                            "commanded_peak_n": peak, "bus_load": float(st.get("load", math.nan))}
                s.counters = {**{k: v for k, v in host_state.items() if k != "peak"}, **emu_state, **lc,
                              **{f"bus_{k}": float(st[k]) for k in ("frames", "errors", "dropped", "lost_corrupt",
                                                                      "duplicated", "babbled", "queue_drops",
                                                                      "receive_drops") if k in st}}
                samples.append(s)
                print(f"soak: t={s.t_s / 60:5.1f} min host {s.levels['host_rss_kib'] / 1024:.1f} MiB, emulator "
                      f"{s.levels['emulator_rss_kib'] / 1024:.1f} MiB, latency p50 {s.levels['latency_p50_ms']:.2f} "
                      f"p99 {s.levels['latency_p99_ms']:.2f} ms ({len(lat)}), peak {peak:.2f} N, rings "
                      f"{s.counters.get('host_rings', 0):.0f}, bus errors {s.counters.get('bus_errors', 0):.0f}",
                      flush=True)
                next_at += args.sample_s
                if now - t0 >= seconds - 0.5:
                    break
            ctl.clear_faults(CHANNEL)
        finally:
            if hand is not None:
                hand.close()
            listener.close()
            ctl.close()
            emu_rc = emu.stop(signal.SIGINT)
            host_rc = host.stop(signal.SIGINT, timeout=30.0)
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    if summary is None:
        failures.append("the host wrote no summary")
    elif summary.get("error"):
        failures.append(f"the host ended early: {summary['error']}")
    vs = verdicts(samples, int(args.warmup))
    header = [f"Scene `{scene.relative_to(root) if scene.is_relative_to(root) else scene}`; the demo's scenario "
              f"`{first}` once, then `press-slide` cycles ({hand.cycles if hand else 0} scenarios run) through the "
              f"emulator's live hand; {len(samples)} samples over {args.minutes:g} min.",
              f"Faults on the bus: drop p={args.drop:g}, corrupt p={args.corrupt:g} (retransmitted), duplicate "
              f"p={args.duplicate:g}, delay {args.delay_us} us + 0..{args.jitter_us} us, a babbling node on "
              f"0x{BABBLE_ID:03X} every {args.babble_period_us} us.",
              f"Latency: the board's last patch_state to the host's next ring_update, from the frames' bus times; "
              f"the force: every force_report's commanded |F| against the board's limit {FORCE_LIMIT_N:g} N.",
              f"Exit: host {host_rc}, emulator {emu_rc}; host summary: " + (
                  ", ".join(f"{k} {summary.get(k)}" for k in (
                      "latency_p50_ms", "latency_p99_ms", "latency_samples", "handshakes", "rehandshakes_fault",
                      "rehandshakes_reidentified", "rehandshakes_reconnect", "rehandshakes_silent", "identity_repeats",
                      "reconnects", "reidentifications", "decode_errors", "downloads", "downloads_deferred", "tx_deferred",
                      "tx_refused_by_bus", "faults", "cuts_made", "faces_start", "faces_end"))
                  if summary is not None else "none")]
    if summary is not None:
        header.append(handshake_causes(summary))
        if not handshakes_explained(summary):
            failures.append("a handshake after the first has no cause in the host's summary")
    last = samples[-1].counters if samples else {}
    if last.get("listener_nonfinite_forces", 0) or last.get("listener_over_limit", 0):
        failures.append("a force_report was non-finite or over the limit")
    if failures:
        header.append("Failures: " + "; ".join(failures))
    plot_name = None
    if samples:
        plot(samples, out / "soak.png")
        plot_name = "soak.png"
    (out / "report.md").write_text(markdown(samples, vs, header, float(args.sample_s), plot_name))
    (out / "samples.json").write_text(json.dumps([{"t_s": s.t_s, **s.levels, **s.counters} for s in samples]))
    print(f"soak: report {out / 'report.md'}" + (f", plot {out / 'soak.png'}" if plot_name else ""))
    for f in failures:
        print(f"soak: {f}", file=sys.stderr)
    not_flat = [v.name for v in vs if not v.flat]
    if not_flat:
        print(f"soak: not flat: {', '.join(not_flat)}", file=sys.stderr)
    return 1 if failures or not_flat or not samples else 0
