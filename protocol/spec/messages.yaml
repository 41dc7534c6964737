# The CAN message set of the haptic simulator: the single source of truth.
# protocol/generator/generate.py turns this file into the C++ header codec (protocol/include/protocol/spec_*.hpp),
# the Python codec (tools/hapticsim/protocol/_spec.py), the DBC (protocol/generated/hapticsim.dbc) and the
# generated tables of protocol/README.md. Edit here, run the generator, commit both.
#
# Wire rules (see README): little-endian, packed, no alignment. Fixed-point fields carry `scale` (the resolution,
# one LSB in `unit`) and saturate at their base type's range, setting the message's saturation flag when it has
# one. float32 fields must be finite. Enumerations and flag sets are closed: a decoder rejects unknown values
# and unknown bits; an identifier a receiver must be able to answer "unknown" to is a plain u8 instead, with
# `names: <enum>` naming its known values (register ids, command ops). Arrays are preceded by their count field. Fields with `if_feature` are present only when
# that bit is set in the message's `features` field ("a patch without cutting carries no cut fields").
# `valid` narrows an integer field to the values the spec allows: {min, max} or {below: capacity (or a list of
# capacities, summed)}, `not` (reserved values), `or` (sentinels such as 255 = none) and `bits` (subfields of the
# byte, each {at: bit or [lo, hi], max}; every other bit must be 0). A message's `spans` say that the indices an
# array addresses stay inside a capacity: first + len(array) <= within. Both codecs reject a value outside these
# rules with out_of_range, on decode and on encode.

# 2.0: reg and op are plain u8 ids, command/command_reply added, patch_node carries its home spring.
# 2.1: the board's contract (state machine, commands, fault classes, register access by state) is part of the spec;
# fault bits stack_guard and self_test; registers watchdog_ramp and force_at_full_duty_x/y/z.
# 2.2: patch_node and patch_face carry the host's mesh index (the board keeps its contact state across a patch
# swap by it); a cutting patch carries its material's cut hysteresis and cut give.
# 2.3: force_report's force and normal are what the safety stage commands to the motors (force limit, slew limit,
# watchdog ramp, output off); the technique's request before it travels beside them as requested, requested_normal.
# 2.4: patch_download carries the patch's spring law (the [0130] power law's exponent, 0 for Hooke) and the scale of
# its return half-springs (claims 10-12, 40-44: the haptic force from them; 0 for the net spring force).
protocol_version: {major: 2, minor: 4}

capacities:
  patch_nodes: 32      # board-simulated nodes of the local patch (contact face + level-one nodes)
  patch_springs: 128
  patch_faces: 64
  patch_ring: 32       # level-two ring nodes, held where the host last said
  stream_nodes: 19     # node deltas per patch_state / ring_update message: 7 + 19*3 = 64 bytes, one CAN FD frame

enums:
  board_state:
    doc: State machine of the actuator board; the host uses the same values.
    values: {boot: 0, idle: 1, ready: 2, in_contact: 3, fault: 4, timeout: 5}
  board_event:
    doc: Input of the board's state machine (the transition table under `board`); never on the wire.
    values: {boot_ok: 0, boot_failed: 1, arm: 2, disarm: 3, contact_begin: 4, contact_end: 5, watchdog_expired: 6,
             fault: 7, clear_fault: 8}
  host_state:
    doc: State of the host simulator, carried in its heartbeat.
    values: {starting: 0, running: 1, paused: 2, stopping: 3}
  technique:
    doc: Contact technique run by the board inside the patch ([0087]-[0101]).
    values: {sticky_node: 0, shrink_face: 1, push_face: 2}
  register_status:
    doc: Result of a register read or write.
    values: {ok: 0, unknown_register: 1, read_only: 2, out_of_range: 3, unsupported_feature: 4, wrong_state: 5}
  contact_kind:
    doc: What a contact event reports.
    values: {contact_made: 0, face_changed: 1, leaving_patch: 2, contact_lost: 3}
  cut_kind:
    doc: What a cut event reports ([0112] cutting force threshold).
    values: {threshold_crossed: 0, cut_start: 1, cut_stop: 2, face_transition: 3}
  command_op:
    doc: "Operation of a host command. 0 is disarm, so a zeroed command can only make the board safer."
    values: {disarm: 0, arm: 1, clear_fault: 2, step: 3}
  command_status:
    doc: Result of a host command.
    values: {ok: 0, unknown_command: 1, wrong_state: 2, faults_latched: 3, unsupported: 4, bad_argument: 5}

flags:
  fault_bits:
    doc: "Latched board faults. Every bit but watchdog_expired forces the board into `fault` and zero motor force;
      watchdog_expired is the latch of the host watchdog (state timeout, or idle after a disarm)."
    base: u16
    bits: {watchdog_expired: 0, force_limit: 1, slew_limit: 2, non_finite: 3, encoder_fault: 4, bus_off: 5,
           rx_overrun: 6, patch_invalid: 7, saturation: 8, over_temperature: 9, under_voltage: 10, config_invalid: 11,
           stack_guard: 12, self_test: 13}
    # Named subsets (masks in the generated code). Which command clears a latched bit:
    groups:
      cleared_by_arm: [watchdog_expired]  # only an explicit arm; clear_fault and a new handshake keep it
      needs_reset: [stack_guard, self_test]  # never cleared over the bus: the board must restart
  feature_bits:
    doc: Features built into a board (identity) and enabled for a scene (register features_enabled, patch features).
    base: u16
    bits: {sticky_node: 0, shrink_face: 1, push_face: 2, cutting: 3, friction: 4, second_tool: 5, jaw: 6, buttons: 7}
  tool_flags:
    doc: Per-tool status bits in the tool state and force report.
    base: u8
    bits: {button_0: 0, button_1: 1, button_2: 2, button_3: 3, in_contact: 4, cutting: 5, saturated: 6}
  material_flags:
    doc: Material of a patch.
    base: u8
    bits: {cuttable: 0, layered: 1, fixed_boundary: 2}

board:
  # The board's closed state machine: a (state, event) pair that is not listed is rejected with the state unchanged,
  # so no event moves the board into a driving state by a path nobody wrote down.
  transitions:
    boot: {boot_ok: idle, boot_failed: fault, fault: fault}
    idle: {arm: ready, fault: fault}
    ready: {contact_begin: in_contact, disarm: idle, watchdog_expired: timeout, fault: fault}
    in_contact: {contact_end: ready, disarm: idle, watchdog_expired: timeout, fault: fault}
    timeout: {arm: ready, disarm: idle, fault: fault}
    fault: {clear_fault: idle}
  # The motor outputs are driven only in these states; timeout ramps them down, fault cuts them at once.
  driving: [ready, in_contact]
  # Named sets of states for the registers' `writable_in`.
  state_sets:
    never: []
    any: [boot, idle, ready, in_contact, fault, timeout]
    not_driving: [boot, idle, fault, timeout]
  # The state-machine event each host command raises; `lockstep`: only a lock-step board runs it (else `unsupported`).
  commands:
    disarm: {event: disarm}
    arm: {event: arm}
    clear_fault: {event: clear_fault}
    step: {lockstep: true}

registers:
  # type: u32 or f32 (the value travels as the 32-bit pattern). writable_in: a state set of `board` or a list of
  # states; `never` is read-only. feature: the register exists only on a board built with that feature bit.
  # values: the value names an enumeration member whose same-named feature bit the board must have (technique), or
  # is a set of feature_bits the board must have (feature_bits).
  # A write is checked in this order, the first failure is the reply's status and leaves the value unchanged:
  # unknown_register, read_only (writable_in never), out_of_range (outside [min, max] or not finite),
  # unsupported_feature (feature or values not built in), wrong_state (the board's state is not in writable_in).
  # A read answers unknown_register or unsupported_feature (feature not built in), else ok with the value.
  - {id: 0x01, name: features_enabled, type: u32, unit: "", min: 0, max: 255, default: 0, writable_in: not_driving,
     values: feature_bits, doc: "feature_bits the scene uses; bits the board lacks are rejected (unsupported_feature)"}
  - {id: 0x02, name: technique, type: u32, unit: "", min: 0, max: 2, default: 0, writable_in: not_driving,
     values: technique, doc: "technique enum; a technique the board lacks is rejected (unsupported_feature)"}
  - {id: 0x03, name: stiffness_gain, type: f32, unit: "1", min: 0.0, max: 4.0, default: 1.0, writable_in: not_driving,
     doc: "scale on the patch spring force before the force limit"}
  - {id: 0x04, name: damping_gain, type: f32, unit: "1", min: 0.0, max: 4.0, default: 1.0, writable_in: not_driving,
     doc: "scale on k_d"}
  - {id: 0x05, name: force_limit, type: f32, unit: N, min: 0.0, max: 20.0, default: 8.0, writable_in: not_driving,
     doc: "magnitude limit of the commanded force"}
  - {id: 0x06, name: slew_limit, type: f32, unit: N/s, min: 0.0, max: 20000.0, default: 2000.0, writable_in: not_driving,
     doc: "rate limit of the commanded force"}
  - {id: 0x07, name: tool_state_rate, type: u32, unit: Hz, min: 0, max: 1000, default: 1000, writable_in: any,
     doc: "0 stops the stream"}
  - {id: 0x08, name: patch_state_rate, type: u32, unit: Hz, min: 0, max: 1000, default: 1000, writable_in: any,
     doc: "0 stops the stream"}
  - {id: 0x09, name: force_report_rate, type: u32, unit: Hz, min: 0, max: 1000, default: 50, writable_in: any,
     doc: "0 stops the stream"}
  - {id: 0x0A, name: heartbeat_rate, type: u32, unit: Hz, min: 1, max: 100, default: 10, writable_in: not_driving,
     doc: "board heartbeat"}
  - {id: 0x0B, name: watchdog_timeout, type: u32, unit: ms, min: 10, max: 5000, default: 200, writable_in: not_driving,
     doc: "no valid host frame for this long latches watchdog_expired"}
  - {id: 0x0C, name: nodes_per_update, type: u32, unit: "", min: 1, max: 32, default: 32, writable_in: any,
     doc: "patch nodes per patch_state update (classic profile streams fewer, round-robin)"}
  - {id: 0x0D, name: cut_threshold, type: f32, unit: N, min: 0.0, max: 50.0, default: 3.0, writable_in: not_driving,
     feature: cutting, doc: "cutting force threshold [0112]; a patch's own threshold takes precedence, 0 disables"}
  - {id: 0x0E, name: loop_rate, type: u32, unit: Hz, min: 0, max: 100000, default: 10000, writable_in: never,
     doc: "fast loop rate"}
  - {id: 0x0F, name: uptime, type: u32, unit: ms, min: 0, max: 4294967295, default: 0, writable_in: never,
     doc: "board uptime"}
  - {id: 0x10, name: watchdog_ramp, type: u32, unit: ms, min: 1, max: 1000, default: 20, writable_in: not_driving,
     doc: "after a watchdog expiry the force ramps to zero within this time (and back up after arm)"}
  - {id: 0x11, name: force_at_full_duty_x, type: f32, unit: N, min: 0.01, max: 100.0, default: 4.0,
     writable_in: not_driving, doc: "force the x axis produces at 100 % PWM duty (actuator calibration)"}
  - {id: 0x12, name: force_at_full_duty_y, type: f32, unit: N, min: 0.01, max: 100.0, default: 4.0,
     writable_in: not_driving, doc: "as force_at_full_duty_x, y axis"}
  - {id: 0x13, name: force_at_full_duty_z, type: f32, unit: N, min: 0.01, max: 100.0, default: 4.0,
     writable_in: not_driving, doc: "as force_at_full_duty_x, z axis"}

structs:
  node_delta:
    doc: "Displacement of a node from its home position, block-scaled: LSB = 10 um * 2^shift (shift from the message's `scale`)."
    fields:
      - {name: d, type: i8, count: 3, unit: LSB, valid: {not: [-128]}, doc: "x, y, z; -128 is reserved (never sent)"}
  patch_node:
    fields:
      - {name: pos, type: fixed, base: i16, scale: 1.0e-5, unit: m, count: 3, doc: "position relative to the patch origin"}
      - {name: home, type: fixed, base: i16, scale: 1.0e-5, unit: m, count: 3, doc: "home position relative to the patch origin"}
      - {name: mass, type: f32, unit: kg, doc: "node mass, > 0"}
      - {name: home_k_s, type: f32, unit: N/m, doc: "spring constant of the node's home spring [0044], >= 0"}
      - {name: home_k_d, type: f32, unit: N*s/m, doc: "damping constant of the node's home spring [0044], >= 0"}
      - {name: id, type: u32, valid: {max: 2147483647},
         doc: "the node's index in the host's mesh, unique in the patch: a node in two patches keeps its board state across the swap"}
  patch_spring:
    fields:
      - {name: a, type: u8, valid: {below: [patch_nodes, patch_ring]}, doc: "node index"}
      - {name: b, type: u8, valid: {below: [patch_nodes, patch_ring]},
         doc: "node index != a; indices >= node_count name ring nodes (index - node_count)"}
      - {name: k_s, type: f32, unit: N/m, doc: "spring constant"}
      - {name: k_d, type: f32, unit: N*s/m, doc: "damping constant"}
      - {name: rest, type: fixed, base: u16, scale: 1.0e-5, unit: m, doc: "rest length, 0..0.655 m"}
  patch_face:
    fields:
      - {name: n, type: u8, count: 3, valid: {below: [patch_nodes, patch_ring]},
         doc: "node indices (as in patch_spring: >= node_count name ring nodes), counter-clockwise seen from outside"}
      - {name: id, type: u32, valid: {max: 2147483647}, doc: "the face's index in the host's mesh, unique in the patch"}
  ring_node:
    fields:
      - {name: node, type: u8, doc: "global-to-patch link: index of the ring node in the host's ring ordering"}
      - {name: pos, type: fixed, base: i16, scale: 1.0e-5, unit: m, count: 3, doc: "initial position relative to the origin; ring_update deltas are relative to it"}

messages:
  # id: 11-bit identifier; lower wins arbitration, so the order is urgency. dir: b2h (board to host) / h2b.
  - name: fault
    id: 0x010
    dir: b2h
    doc: Sent at once when a fault bit is raised (and repeated while latched, at the heartbeat rate).
    fields:
      - {name: faults, type: flags, of: fault_bits, doc: "all latched faults"}
      - {name: raised, type: flags, of: fault_bits, doc: "faults raised since the last fault message"}
      - {name: state, type: enum, of: board_state}
      - {name: detail, type: u8, doc: "index of the offending node, register or tool, 255 if none"}
      - {name: tick, type: u16, unit: tick, doc: "low 16 bits of the board tick (100 us at 10 kHz)"}
  - name: command
    id: 0x012
    dir: h2b
    doc: "Explicit host command (arm, disarm, clear_fault, step); always answered by command_reply."
    fields:
      - {name: op, type: u8, names: command_op, doc: "command_op; an unknown op is answered unknown_command"}
      - {name: seq, type: u8, doc: "echoed in the reply"}
      - {name: arg, type: u32, doc: "step: board ticks to run (1..65535); 0 for the other ops"}
  - name: command_reply
    id: 0x013
    dir: b2h
    doc: "Result of a command, sent when it is done (step: after the ticks ran), with the state it left."
    fields:
      - {name: op, type: u8, names: command_op, doc: "echo of the command"}
      - {name: seq, type: u8, doc: "echo of the command"}
      - {name: status, type: enum, of: command_status}
      - {name: state, type: enum, of: board_state, doc: "state after the command"}
      - {name: faults, type: flags, of: fault_bits, doc: "faults still latched after the command"}
      - {name: tick, type: u32, unit: tick, doc: "board tick after the command"}
  - name: heartbeat_board
    id: 0x020
    dir: b2h
    doc: Board liveness, state and counters.
    fields: &heartbeat_fields
      - {name: state, type: enum, of: board_state}
      - {name: seq, type: u8, doc: "increments per heartbeat"}
      - {name: faults, type: flags, of: fault_bits}
      - {name: uptime, type: u32, unit: ms}
      - {name: rx_frames, type: u16, doc: "frames received, wrapping"}
      - {name: tx_frames, type: u16, doc: "frames sent, wrapping"}
      - {name: rx_errors, type: u16, doc: "frames rejected by the decoder or reassembler, wrapping"}
      - {name: tx_dropped, type: u16, doc: "frames not sent because the queue was full, wrapping"}
  - name: heartbeat_host
    id: 0x021
    dir: h2b
    doc: Host liveness; any valid host frame feeds the board watchdog, this one guarantees a minimum rate.
    fields:
      - {name: state, type: enum, of: host_state}
      - {name: seq, type: u8}
      - {name: faults, type: flags, of: fault_bits, doc: "faults the host has seen from the board, echoed"}
      - {name: uptime, type: u32, unit: ms}
      - {name: rx_frames, type: u16}
      - {name: tx_frames, type: u16}
      - {name: rx_errors, type: u16}
      - {name: tx_dropped, type: u16}
  - name: force_report
    id: 0x030
    dir: b2h
    doc: "The haptic force commanded to the motors after the safety stage, and the force the technique requested."
    saturation_flag: {field: flags, bit: saturated}
    fields:
      - {name: tool, type: u8, valid: {max: 1}, doc: "0, or 1 with second_tool"}
      - {name: flags, type: flags, of: tool_flags}
      - {name: tick, type: u16, unit: tick}
      - {name: force, type: fixed, base: i16, scale: 1.0e-3, unit: N, count: 3,
         doc: "commanded to the motors after the safety stage: what the hand feels (0 with the output off)"}
      - {name: normal, type: fixed, base: i16, scale: 1.0e-3, unit: N,
         doc: "normal component of force: requested_normal scaled as the safety stage scaled the request"}
      - {name: requested, type: fixed, base: i16, scale: 1.0e-3, unit: N, count: 3,
         doc: "requested by the contact technique (after the cut give), before the safety stage"}
      - {name: requested_normal, type: fixed, base: i16, scale: 1.0e-3, unit: N,
         doc: "component of requested along the contact face normal, > 0 pushes the tool out"}
  - name: tool_state
    id: 0x040
    dir: b2h
    doc: Tool point and axis from the encoders, per tool.
    saturation_flag: {field: flags, bit: saturated}
    fields:
      - {name: tool, type: u8, valid: {max: 1}, doc: "0, or 1 with second_tool"}
      - {name: flags, type: flags, of: tool_flags}
      - {name: tick, type: u32, unit: tick, doc: "board tick of the encoder sample"}
      - {name: point, type: fixed, base: i16, scale: 1.0e-5, unit: m, count: 3, doc: "tool point, workspace frame"}
      - {name: axis, type: fixed, base: i16, scale: 3.0518509475997192e-5, unit: "1", count: 3, doc: "unit tool axis (LSB 1/32767, so +-1 is exact)"}
      - {name: jaw, type: fixed, base: i16, scale: 1.0e-4, unit: rad, doc: "jaw opening angle (0 without jaw)"}
  - name: patch_state
    id: 0x050
    dir: b2h
    doc: "The deformation stream: node displacements of the local patch, sliced into messages of <= 19 nodes."
    fields:
      - {name: patch_id, type: u8}
      - {name: seq, type: u8, doc: "update number; all slices of one update share it"}
      - {name: tick, type: u16, unit: tick, doc: "low 16 bits of the board tick"}
      - {name: first_node, type: u8, doc: "patch index of nodes[0]"}
      - {name: scale, type: u8, valid: &node_scale {bits: {shift: {at: [0, 3], max: 12}, saturated: {at: 7}}},
         doc: "bits 0-3: shift (LSB = 10 um * 2^shift, 0..12); bit 7: saturated; bits 4-6 reserved (0)"}
      - {name: count, type: u8, doc: "nodes in this slice"}
      - {name: nodes, type: array, of: node_delta, count_field: count, max: stream_nodes}
    spans: [{first: first_node, array: nodes, within: patch_nodes}]
  - name: ring_update
    id: 0x060
    dir: h2b
    doc: "Level-two ring positions computed by the host's propagation, same encoding as patch_state; each delta is relative to the ring entry's pos in patch_download."
    fields:
      - {name: patch_id, type: u8}
      - {name: seq, type: u8}
      - {name: first_node, type: u8, doc: "ring index of nodes[0]"}
      - {name: scale, type: u8, valid: *node_scale, doc: "as in patch_state"}
      - {name: count, type: u8}
      - {name: nodes, type: array, of: node_delta, count_field: count, max: stream_nodes}
    spans: [{first: first_node, array: nodes, within: patch_ring}]
  - name: contact_event
    id: 0x070
    dir: b2h
    doc: Contact state changes found by the board's fast loop (block 540 follows the face inside the patch).
    fields:
      - {name: kind, type: enum, of: contact_kind}
      - {name: tool, type: u8, valid: {max: 1}, doc: "0, or 1 with second_tool"}
      - {name: patch_id, type: u8}
      - {name: face, type: u8, valid: {below: patch_faces, or: [255]}, doc: "patch face index now in contact (255 when lost or leaving)"}
      - {name: tick, type: u32, unit: tick}
  - name: cut_event
    id: 0x080
    dir: b2h
    doc: Cutting events (only with the cutting feature); the host performs the topology change.
    saturation_flag: {field: flags, bit: saturated}
    fields:
      - {name: kind, type: enum, of: cut_kind}
      - {name: tool, type: u8, valid: {max: 1}, doc: "0, or 1 with second_tool"}
      - {name: patch_id, type: u8}
      - {name: face, type: u8, valid: {below: patch_faces, or: [255]}, doc: "face being cut (face_transition: the face entered; 255 none)"}
      - {name: flags, type: flags, of: tool_flags}
      - {name: tick, type: u16, unit: tick}
      - {name: point, type: fixed, base: i16, scale: 1.0e-5, unit: m, count: 3, doc: "cut point (transition point) relative to the patch origin"}
      - {name: force, type: fixed, base: i16, scale: 1.0e-3, unit: N, doc: "normal force at the event"}
  - name: time_sync_request
    id: 0x090
    dir: h2b
    doc: Host clock sample; the reply maps board ticks to host time (offset and drift, NTP style).
    fields:
      - {name: host_time, type: u64, unit: us, doc: "host clock at transmission"}
  - name: time_sync_reply
    id: 0x091
    dir: b2h
    doc: Answer to time_sync_request, sent at once.
    fields:
      - {name: host_time, type: u64, unit: us, doc: "echo of the request"}
      - {name: board_tick, type: u32, unit: tick, doc: "board tick when the request arrived"}
  - name: patch_download
    id: 0x100
    dir: h2b
    multi_frame: true
    doc: The local patch, sent on contact and after each topology change (multi-frame).
    features_field: features
    fields:
      - {name: patch_id, type: u8}
      - {name: features, type: flags, of: feature_bits, doc: "features this patch uses"}
      - {name: material, type: flags, of: material_flags}
      - {name: origin, type: f32, unit: m, count: 3, doc: "patch origin in the workspace frame"}
      - {name: contact_face, type: u8, valid: {below: patch_faces}, doc: "face index of the current contact face"}
      - {name: node_count, type: u8}
      - {name: spring_count, type: u8}
      - {name: face_count, type: u8}
      - {name: ring_count, type: u8}
      - {name: cut_threshold, type: fixed, base: u16, scale: 1.0e-3, unit: N, if_feature: cutting, doc: "[0112]"}
      - {name: cut_hysteresis, type: u8, unit: "%", if_feature: cutting, valid: {max: 99},
         doc: "[0117] the cut stops when the block 650 normal force falls below (100 - this) % of cut_threshold; 0: the patent's rule"}
      - {name: cut_give, type: u8, unit: "%", if_feature: cutting, valid: {max: 100},
         doc: "[0112] while cutting, the rendered force is reduced by this share (the give of the tissue); 0: none"}
      - {name: friction, type: fixed, base: u16, scale: 1.0e-4, unit: "1", if_feature: friction, doc: "Coulomb coefficient"}
      - {name: spring_power, type: fixed, base: u16, scale: 1.0e-3, unit: "1",
         doc: "[0130] the patch's springs pull with k_s |e|^p (e the extension): p here, 1 <= p <= 10; 0: Hooke's law of equation (1)"}
      - {name: return_scale, type: fixed, base: u16, scale: 1.0e-3, unit: "1",
         doc: "claims 10-12, 40-44: the haptic force comes from return half-springs of this many times each spring's k_s and k_d, not from the springs that deform the patch; 0: from the net spring force"}
      - {name: nodes, type: array, of: patch_node, count_field: node_count, max: patch_nodes}
      - {name: springs, type: array, of: patch_spring, count_field: spring_count, max: patch_springs}
      - {name: faces, type: array, of: patch_face, count_field: face_count, max: patch_faces}
      - {name: ring, type: array, of: ring_node, count_field: ring_count, max: patch_ring}
  - name: register_write
    id: 0x200
    dir: h2b
    doc: Configuration write; always answered by register_reply.
    fields:
      - {name: reg, type: u8, names: register, doc: "register id; an unknown id is answered unknown_register"}
      - {name: seq, type: u8, doc: "echoed in the reply"}
      - {name: value, type: u32, doc: "u32, or the bit pattern of an f32"}
  - name: register_read
    id: 0x201
    dir: h2b
    doc: Configuration read; answered by register_reply.
    fields:
      - {name: reg, type: u8, names: register, doc: "register id; an unknown id is answered unknown_register"}
      - {name: seq, type: u8}
  - name: register_reply
    id: 0x202
    dir: b2h
    doc: Result of a register read or write with the value in effect.
    fields:
      - {name: reg, type: u8, names: register, doc: "echo of the request's id, known or not"}
      - {name: seq, type: u8}
      - {name: status, type: enum, of: register_status}
      - {name: value, type: u32, doc: "value after the write, or the value read"}
  - name: identity_request
    id: 0x300
    dir: h2b
    doc: "Starts the handshake; answered by identity. Clears latched faults like clear_fault, never watchdog_expired."
    fields:
      - {name: version_major, type: u8}
      - {name: version_minor, type: u8}
  - name: identity
    id: 0x301
    dir: b2h
    doc: Board identity and capabilities; the host negotiates features from it.
    fields:
      - {name: version_major, type: u8}
      - {name: version_minor, type: u8}
      - {name: features, type: flags, of: feature_bits, doc: "features built into the firmware"}
      - {name: max_nodes, type: u8}
      - {name: max_springs, type: u8}
      - {name: max_faces, type: u8}
      - {name: max_ring, type: u8}
      - {name: loop_rate, type: u16, unit: Hz}
      - {name: firmware_version, type: u16}
      - {name: serial, type: u32}

profiles:
  # rate: messages per second; nodes: node deltas per update (patch_state, ring_update), split into messages.
  fd:
    doc: "CAN FD, 1 Mbit/s arbitration, 5 Mbit/s data (default)"
    fd: true
    nominal_bitrate: 1000000
    data_bitrate: 5000000
    load_limit: 0.40
    rates: {fault: 1, heartbeat_board: 10, heartbeat_host: 10, force_report: 50, tool_state: 1000,
            patch_state: 1000, ring_update: 20, contact_event: 5, cut_event: 5, time_sync_request: 1, time_sync_reply: 1}
    nodes: {patch_state: 32, ring_update: 32}
  classic:
    doc: "Classic CAN, 1 Mbit/s"
    fd: false
    nominal_bitrate: 1000000
    data_bitrate: 1000000
    load_limit: 0.70
    rates: {fault: 1, heartbeat_board: 10, heartbeat_host: 10, force_report: 20, tool_state: 400,
            patch_state: 250, ring_update: 10, contact_event: 5, cut_event: 5, time_sync_request: 1, time_sync_reply: 1}
    nodes: {patch_state: 8, ring_update: 8}
