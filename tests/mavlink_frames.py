"""Test helper: hostile MAVLink 2 frames, built from pymavlink's generated message classes.

Used by the fuzz tests (hypothesis draws the values) and by bench/bench_uav_fuzz.py (a seeded random.Random
draws them): a frame of any message with any field values its wire types can carry (so the CRC is valid and
only the content is bad), and the mutations a link can do to a frame (truncated, bit-flipped, a wrong length
byte with the CRC made to match, a forged header in front).
"""

from __future__ import annotations

import math
import struct

from fastcrc.crc16 import mcrf4xx
from pymavlink.dialects.v20 import development as dialect

INT_RANGES = {
    "uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1), "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1), "uint64_t": (0, 2**64 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}
SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e-45)

# What the endpoint acts on (it ignores the rest of the dialect): the messages worth filling with bad fields
VEHICLE_INPUTS = ("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET", "PARAM_REQUEST_READ", "PARAM_REQUEST_LIST",
                  "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT", "MISSION_REQUEST",
                  "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_ACK", "HEARTBEAT",
                  "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT")
# What a companion reads from its vehicle
COMPANION_INPUTS = ("HEARTBEAT", "GLOBAL_POSITION_INT", "ATTITUDE", "SYS_STATUS", "EXTENDED_SYS_STATE",
                    "HOME_POSITION", "STATUSTEXT", "COMMAND_ACK")


def message_class(name: str):
    return dialect.mavlink_map[getattr(dialect, f"MAVLINK_MSG_ID_{name}")]


def field_kinds(cls) -> list[tuple[str, str, int]]:
    """(name, C type, array length) of each field, in the encoder's argument order."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    return [(name, kind, lengths[name]) for name, kind in zip(cls.fieldnames, cls.fieldtypes)]


def frame(cls, values: list, *, sysid: int = 255, compid: int = 190, seq: int = 0) -> bytes:
    """A MAVLink 2 frame of ``cls`` with ``values`` (encoder order), its CRC valid."""
    mav = dialect.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return bytes(cls(*values).pack(mav, force_mavlink1=False))


def with_length(data: bytes, length: int) -> bytes:
    """``data`` (one frame) with its payload cut or zero-padded to ``length`` and the CRC made to match."""
    payload = data[10:10 + data[1]][:length].ljust(length, b"\0")
    header = bytes([data[0], length]) + data[2:10]
    msg_id = data[7] | data[8] << 8 | data[9] << 16
    crc_extra = dialect.mavlink_map[msg_id].crc_extra if msg_id in dialect.mavlink_map else 0
    return header + payload + struct.pack("<H", mcrf4xx(header[1:] + payload + bytes([crc_extra])))


def forged_header(length: int, msg_id: int = 76) -> bytes:
    """A MAVLink 2 header promising ``length`` payload bytes that never come (it swallows what follows)."""
    return bytes([0xFD, length, 0, 0, 0, 255, 190]) + msg_id.to_bytes(3, "little")
