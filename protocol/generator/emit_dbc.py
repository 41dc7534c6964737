"""Writes protocol/generated/hapticsim.dbc: every single-frame message of the CAN FD profile with its signals
(arrays expanded to their capacity; a frame that carries fewer elements decodes with cantools'
allow_truncated=True), register values multiplexed by their register id (f32 registers as float signals), so
cantools and bus analysers decode the streams without our code. A multi-frame message (patch_download) has the
signals of its frames: the transfer header (transfer_id, frame_index, the multiplexer) in every frame and, in frame
0 only, the transfer length and the payload's leading fixed-offset fields (up to the first optional field or
array); its whole payload spans frames, which hapticsim.protocol.dbc.DbcDecoder joins (as it joins the classic
profile's multi-frame transfers, whose ids the DBC describes with their CAN FD layout) before decoding it
(protocol/README.md, "Third-party tools")."""

from __future__ import annotations

from spec_model import INT_RANGE, SCALAR_SIZE, Field, Spec

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def fd_round_up(n: int) -> int:
    for x in FD_LENGTHS:
        if x >= n:
            return x
    raise ValueError(n)


def _num(x: float) -> str:
    if isinstance(x, int):
        return str(x)
    if float(x).is_integer() and abs(x) < 2**53:
        return str(int(x))
    return repr(float(x))


def _signals(spec: Spec, f: Field, prefix: str, offset: int, out: list[tuple[str, int, Field]]) -> int:
    """Appends (signal name, byte offset, field) and returns the next offset."""
    if f.type == "array":
        st = spec.structs[f.of]
        for i in range(f.max):
            for sf in st.fields:
                offset = _signals(spec, sf, f"{prefix}{f.name}_{i}_", offset, out)
        return offset
    size = SCALAR_SIZE[f.base]
    for c in range(f.count):
        name = f"{prefix}{f.name}" + (f"_{c}" if f.count > 1 else "")
        out.append((name, offset, f))
        offset += size
    return offset


MF_HEADER = 3        # transfer_id u8, frame_index u16 LE (protocol/include/protocol/transport.hpp)
MF_LENGTH = 2        # frame 0: the payload length u16 LE, then the payload


class _Out:
    """The DBC's sections, filled message by message."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.valtypes: list[str] = []
        self.vals: list[str] = []

    def signal(self, spec: Spec, msg_id: int, name: str, byte: int, f: Field, rx: str, marker: str = "") -> None:
        bits = SCALAR_SIZE[f.base] * 8
        signed = f.base.startswith("i")
        if f.base == "f32":
            lo, hi, factor = -3.4028234663852886e38, 3.4028234663852886e38, 1.0
            self.valtypes.append(f"SIG_VALTYPE_ {msg_id} {name} : 1;")
            signed = True
        elif f.type == "fixed":
            lo_i, hi_i = INT_RANGE[f.base]
            factor = f.scale
            lo, hi = lo_i * factor, hi_i * factor
        else:
            # Integers exactly (a float 2^64 - 1 would print as 2^64); a `valid` range narrows them.
            factor = 1.0
            lo, hi = INT_RANGE[f.base]
            if f.valid is not None and not f.valid.bits:
                lo, hi = f.valid.lo, max([f.valid.hi] + f.valid.also)
        self.lines.append(f' SG_ {name}{marker} : {byte * 8}|{bits}@1{"-" if signed else "+"} ({_num(factor)},0) '
                          f'[{_num(lo)}|{_num(hi)}] "{f.unit if f.type != "array" else ""}" {rx}')
        if f.type == "enum" or f.names:
            e = spec.enums[f.of or f.names]
            self.vals.append(f"VAL_ {msg_id} {name} " + " ".join(f'{v} "{n}"' for n, v in e.values.items()) + " ;")


def _head_fields(fields: list[Field]) -> list[Field]:
    """The leading fields at a fixed payload offset: up to the first optional field or array."""
    out: list[Field] = []
    for f in fields:
        if f.type == "array" or f.if_feature:
            break
        out.append(f)
    return out


def emit(spec: Spec) -> str:
    out = _Out()
    o = out.lines
    o += ['VERSION "hapticsim protocol %d.%d (generated from protocol/spec/messages.yaml)"' % spec.version, "",
          "NS_ :", "", "BS_:", "", "BU_: board host", ""]
    comments: list[str] = []
    fd_attr: list[str] = []
    for m in spec.messages:
        tx = "board" if m.dir == "b2h" else "host"
        rx = "host" if tx == "board" else "board"
        length = 64 if m.multi_frame else fd_round_up(m.max_size)
        o.append(f"BO_ {m.id} {m.name}: {length} {tx}")
        fd_attr.append(f'BA_ "VFrameFormat" BO_ {m.id} 14;')
        if m.doc:
            comments.append(f'CM_ BO_ {m.id} "{m.doc}";')
        if m.multi_frame:
            # Every frame: the transfer header, frame_index the multiplexer; frame 0: the length and the head.
            u8 = Field(name="transfer_id", type="u8", base="u8")
            u16 = Field(name="frame_index", type="u16", base="u16")
            out.signal(spec, m.id, "transfer_id", 0, u8, rx)
            out.signal(spec, m.id, "frame_index", 1, u16, rx, " M")
            o.append(f' SG_ length m0 : {MF_HEADER * 8}|16@1+ (1,0) [0|{m.max_size}] "B" {rx}')
            head: list[tuple[str, int, Field]] = []
            off = MF_HEADER + MF_LENGTH
            for f in _head_fields(m.fields):
                off = _signals(spec, f, "", off, head)
            for name, byte, f in head:
                out.signal(spec, m.id, name, byte, f, rx, " m0")
            comments.append(f'CM_ SG_ {m.id} frame_index "multi-frame transfer: frame 0 carries the length and the '
                            f'payload head; join the frames with hapticsim.protocol.dbc.DbcDecoder for the rest";')
            o.append("")
            continue
        sigs: list[tuple[str, int, Field]] = []
        off = 0
        for f in m.fields:
            off = _signals(spec, f, "", off, sigs)
        # A register message's `value` means what its `reg` names: `reg` is the multiplexer and each register
        # has its own value signal, a float for an f32 register, with the register's range.
        mux = any(f.names == "register" for f in m.fields) and any(f.name == "value" for f in m.fields)
        for name, byte, f in sigs:
            if mux and f.name == "value":
                for r in spec.registers:
                    rname = f"value_{r.name}"
                    if r.type == "f32":
                        out.valtypes.append(f"SIG_VALTYPE_ {m.id} {rname} : 1;")
                    sign = "-" if r.type == "f32" else "+"
                    o.append(f' SG_ {rname} m{r.id} : {byte * 8}|32@1{sign} (1,0) [{_num(r.min)}|{_num(r.max)}] '
                             f'"{r.unit}" {rx}')
                continue
            out.signal(spec, m.id, name, byte, f, rx, " M" if mux and f.names == "register" else "")
        o.append("")
    o += comments
    o.append('BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","reserved","reserved",'
             '"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",'
             '"StandardCAN_FD","ExtendedCAN_FD";')
    o.append('BA_DEF_  "BusType" STRING ;')
    o.append('BA_DEF_DEF_ "VFrameFormat" "StandardCAN_FD";')
    o.append('BA_DEF_DEF_  "BusType" "CAN FD";')
    o.append('BA_ "BusType" "CAN FD";')
    o += fd_attr
    o += out.vals
    o += out.valtypes
    return "\n".join(o) + "\n"
