"""Seeded fuzz traffic for a MAVLink vehicle (issue 15, item 3): every common.xml message with random fields
(NaN, infinities, extremes), garbage, truncated and corrupted frames, and targeted command, parameter and mission
traffic addressed to the vehicle. Used by ``tests/system/test_reliability_fuzz.py``.

:class:`FuzzFrames` yields datagrams (``bytes``) from one ``numpy.random.Generator``: the same seed gives the same
bytes. Frames are MAVLink 2 (some v1), packed by pymavlink's common dialect, from random system and component ids
(mostly a ground station's 255/190, so they reach the vehicle's protocol handlers).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
from pymavlink.dialects.v10 import common as mavlink1
from pymavlink.dialects.v20 import common as mavlink2

INT_RANGES = {"uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1), "uint16_t": (0, 2**16 - 1),
              "int16_t": (-(2**15), 2**15 - 1), "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
              "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1)}
FLOAT_SPECIALS = (math.nan, math.inf, -math.inf, 3.4028235e38, -3.4028235e38, 1e-45, -0.0, 0.0)
MESSAGE_CLASSES = sorted(mavlink2.mavlink_map.values(), key=lambda c: c.id)
"""Every message of pymavlink's common dialect (common.xml and what it includes)."""
PARAM_NAMES = ("MPC_XY_CRUISE", "MIS_TAKEOFF_ALT", "COM_DL_LOSS_T", "NAV_ACC_RAD", "BAT_LOW_THR", "NOPE", "",
               "A" * 16, "mpc_xy_cruise", "\x00\x01\x02")


class FuzzFrames:
    """Random datagrams for a vehicle of system id ``target_system`` (see the module docstring); message ids in
    ``exclude`` are never generated (SETUP_SIGNING on a secure link would legitimately lock unsigned peers out)."""

    def __init__(self, seed: int, target_system: int = 1, exclude: frozenset[int] = frozenset()) -> None:
        self.rng = np.random.default_rng(seed)
        self.target_system = target_system
        self.classes = [c for c in MESSAGE_CLASSES if c.id not in exclude]
        self.counts = {"message": 0, "garbage": 0, "truncated": 0, "corrupted": 0, "command": 0, "param": 0,
                       "mission": 0, "v1": 0}

    # ------------------------------------------------------------------ values
    def _int(self, ftype: str) -> int:
        lo, hi = INT_RANGES[ftype]
        pick = self.rng.integers(0, 5)
        if pick == 0:
            return int(lo)
        if pick == 1:
            return int(hi)
        if pick == 2:
            return 0
        return int(self.rng.integers(lo, hi, endpoint=True, dtype=np.uint64 if lo == 0 else np.int64))

    def _float(self) -> float:
        if self.rng.random() < 0.4:
            return float(FLOAT_SPECIALS[int(self.rng.integers(0, len(FLOAT_SPECIALS)))])
        return float(np.float32(self.rng.normal() * 10.0 ** self.rng.integers(-6, 8)))

    def _value(self, ftype: str, length: int) -> Any:
        if ftype == "char":
            return bytes(self.rng.integers(0, 256, size=max(1, length), dtype=np.uint8)).decode("latin-1")
        one = self._float if ftype in ("float", "double") else (lambda: self._int(ftype))
        return [one() for _ in range(length)] if length else one()

    def _mav(self, v1: bool = False) -> Any:
        gcs = self.rng.random() < 0.8
        sysid = 255 if gcs else int(self.rng.integers(0, 256))
        compid = 190 if gcs else int(self.rng.integers(0, 256))
        mav = (mavlink1 if v1 else mavlink2).MAVLink(None, srcSystem=sysid, srcComponent=compid)
        mav.seq = int(self.rng.integers(0, 256))
        return mav

    # ------------------------------------------------------------------ frames
    def random_message(self) -> bytes:
        """One message of any common.xml type with random fields, targeted at the vehicle half of the time."""
        cls = self.classes[int(self.rng.integers(0, len(self.classes)))]
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
        kwargs = {n: self._value(types[n], lengths[n]) for n in cls.fieldnames}
        if self.rng.random() < 0.5:
            for name in ("target_system", "target_component"):
                if name in kwargs:
                    kwargs[name] = self.target_system if name == "target_system" else 1
        try:
            msg = cls(**kwargs)
        except TypeError:  # this constructor wants its char fields as bytes
            msg = cls(**{k: v.encode("latin-1") if isinstance(v, str) else v for k, v in kwargs.items()})
        return self._pack(msg, "message")

    def _pack(self, msg: Any, kind: str) -> bytes:
        self.counts[kind] += 1
        try:
            return bytes(msg.pack(self._mav()))
        except Exception:  # a value pymavlink itself cannot pack (e.g. an out-of-range char): garbage instead
            return self.garbage()

    def command(self) -> bytes:
        ids = list(mavlink2.enums["MAV_CMD"])
        cmd = int(ids[int(self.rng.integers(0, len(ids)))]) if self.rng.random() < 0.8 else self._int("uint16_t")
        mav = self._mav()
        params = [self._float() for _ in range(7)]
        if self.rng.random() < 0.5:
            msg = mav.command_long_encode(self.target_system, 1, cmd, self._int("uint8_t"), *params)
        else:
            msg = mav.command_int_encode(self.target_system, 1, self._int("uint8_t"), cmd, 0, 0, *params[:4],
                                         self._int("int32_t"), self._int("int32_t"), params[6])
        return self._pack(msg, "command")

    def param(self) -> bytes:
        mav = self._mav()
        name = PARAM_NAMES[int(self.rng.integers(0, len(PARAM_NAMES)))].encode("latin-1")
        pick = self.rng.integers(0, 4)
        if pick == 0:
            msg = mav.param_request_list_encode(self.target_system, 1)
        elif pick == 1:
            msg = mav.param_request_read_encode(self.target_system, 1, name, self._int("int16_t"))
        else:
            msg = mav.param_set_encode(self.target_system, 1, name, self._float(), self._int("uint8_t"))
        return self._pack(msg, "param")

    def mission(self) -> bytes:
        mav = self._mav()
        mtype = int(self.rng.choice([0, 0, 0, 1, 2, 255, 7]))
        seq = self._int("uint16_t") if self.rng.random() < 0.3 else int(self.rng.integers(0, 5))
        pick = self.rng.integers(0, 6)
        if pick == 0:
            msg = mav.mission_count_encode(self.target_system, 1, int(self.rng.integers(0, 6)), mtype)
        elif pick == 1:
            msg = mav.mission_item_int_encode(self.target_system, 1, seq, self._int("uint8_t"), self._int("uint16_t"),
                                              0, 1, *[self._float() for _ in range(4)], self._int("int32_t"),
                                              self._int("int32_t"), self._float(), mtype)
        elif pick == 2:
            msg = mav.mission_request_int_encode(self.target_system, 1, seq, mtype)
        elif pick == 3:
            msg = mav.mission_request_list_encode(self.target_system, 1, mtype)
        elif pick == 4:
            msg = mav.mission_ack_encode(self.target_system, 1, self._int("uint8_t"), mtype)
        else:
            msg = mav.mission_set_current_encode(self.target_system, 1, seq)
        return self._pack(msg, "mission")

    def v1_message(self) -> bytes:
        self.counts["v1"] += 1
        mav = self._mav(v1=True)
        return bytes(mav.command_long_encode(self.target_system, 1, 400, 0, *[self._float() for _ in range(7)])
                     .pack(mav))

    def garbage(self) -> bytes:
        self.counts["garbage"] += 1
        n = int(self.rng.integers(1, 300))
        data = bytearray(self.rng.integers(0, 256, size=n, dtype=np.uint8))
        if self.rng.random() < 0.5:
            data[0] = int(self.rng.choice([0xFD, 0xFE]))  # looks like a frame start
        return bytes(data)

    def truncated(self) -> bytes:
        frame = self.random_message()
        self.counts["truncated"] += 1
        return frame[: int(self.rng.integers(1, max(2, len(frame))))]

    def corrupted(self) -> bytes:
        frame = bytearray(self.random_message())
        self.counts["corrupted"] += 1
        for _ in range(int(self.rng.integers(1, 4))):
            frame[int(self.rng.integers(0, len(frame)))] ^= 1 << int(self.rng.integers(0, 8))
        return bytes(frame)

    def next(self) -> bytes:
        """One datagram: a mix of all of the above (several frames back to back now and then)."""
        makers = (self.random_message, self.random_message, self.command, self.param, self.mission, self.garbage,
                  self.truncated, self.corrupted, self.v1_message)
        data = makers[int(self.rng.integers(0, len(makers)))]()
        if self.rng.random() < 0.1:
            data += makers[int(self.rng.integers(0, len(makers)))]()
        return data

    def __iter__(self) -> Iterator[bytes]:
        while True:
            yield self.next()
