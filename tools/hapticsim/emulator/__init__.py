"""The device emulator: a second, independent implementation of the actuator board in numpy.

It speaks the board side of the CAN protocol, runs its own local-patch loop (sticky node, shrink face,
push face, written from the patent, not translated from firmware/core), drives a model of a 3-DOF
mechanism held by a scripted hand, and keeps the same safety behaviour as the firmware (force clamp,
slew limit, latching host watchdog, NaN guard). The host is developed and tested against it.

Modules (one concept each):
  springs      patent eqs. (1)-(2) [0055], vectorised
  patch        the local patch as flat arrays, with validation that names field, index and value
  geometry     line-triangle test (the tool ray against a face) and face normals
  patch_loop   method 600 (Fig. 17) on the patch: technique, propagation, haptic force, face tracking
  safety       finite guard, force clamp, slew limit, latching watchdog, output stage
  state_machine the board state machine (boot, idle, ready, in_contact, fault, timeout)
  registers    the configuration registers with ranges
  mechanism    3-DOF Cartesian device: inertia, friction, torque limits, encoder quantisation, J^T F
  hand         scripted hand: impedance and trajectories
  timebase     real-time 1 kHz loop with jitter statistics, and lock-step virtual time
  scenarios    named hand scripts (press, press-slide, lift-off, cut, cut-strokes, tremor, jerk, hold)
  device       the board: host messages in, board messages out, one tick() per fast-loop tick
  fast_streams byte-exact encoders of the 1 kHz tool_state / patch_state frames
  link         the protocol glue: CAN frames on a python-can Bus <-> device
  closed_loop  hand + mechanism + board in one simulation
  emulator     the runner: device + link + hand/mechanism + clock + CSV log
  host_stub    a minimal host for tests, benchmarks and --self-host demos
  crosscheck   replay format and builder for the cross-check with the C++ firmware core
  cli          `python -m hapticsim.emulator ...`
  bench        `python -m hapticsim.emulator.bench`
"""
