"""MAVLink 2 message signing on the ground-station links (MAVLINK_REQUIREMENTS.md section 6).

Off unless a key is configured (MAVSDK cannot sign: unsigned links must keep working by default).
The key comes from ``--signing-key HEX64``, from ``--signing-key-file FILE`` (64 hex digits), or from a
SETUP_SIGNING message that is addressed to us (never broadcast) and arrives on a link marked secure
(``--signing-secure-links``, default: serial only). A key set by SETUP_SIGNING is written to the key
file (mode 0600, atomically) if there is one, else kept in memory; an all-zero key with a zero
timestamp clears it. The key is never logged and never exposed as a parameter.

A signed frame has incompat flag 0x01 and a 13-byte block after the CRC: ``link_id`` (1 byte),
``timestamp`` (6 bytes little-endian, 10 us units since 2015-01-01 00:00 UTC) and ``signature`` (6
bytes): the first 48 bits of ``sha256(key + header + payload + CRC + link_id + timestamp)``
(:func:`frame_signature`).

With a key, on every link whose endpoint ``--signing-links`` selects (default: all), the
:class:`LinkSigning` of that link

- signs every outgoing frame (pymavlink's signer on the link's sending ``MAVLink`` object; each link
  has its own ``link_id`` and its own timestamp, which never goes backwards and follows the wall clock:
  before each send it is raised to the wall clock, and pymavlink adds 1 per frame);
- verifies every incoming frame (:meth:`LinkSigning.check`, in this order): an unsigned frame is
  rejected unless it is RADIO_STATUS, or SETUP_SIGNING on a secure link (to replace a lost key), or
  ``--signing-allow-unsigned`` is given (which accepts unsigned frames but still verifies signed ones);
  a signed frame is rejected if its signature is wrong, if its timestamp is not newer than the last
  accepted one of the same (sysid, compid, link_id) stream, or if it is more than one minute behind our
  timestamp. An accepted frame newer than our timestamp raises it. The table of streams is shared by all
  links (as in the C library), so that a frame captured on one link cannot be replayed on another (say,
  from another UDP port).

Rejected frames are dropped, counted (:class:`SigningStats`, and ``LinkStats.signing_rejected``) and
logged (the first of each reason on each link, at most a line a second), with a running total once a
minute. pymavlink's own check is not used for incoming frames: it records a stream's timestamp before
checking the signature (a forged frame would block the stream), applies the one-minute rule only to new
streams, and reports rejections as BAD_DATA.
With no key (or on a link not selected) nothing is signed or checked: every frame is accepted as before.

Timestamp persistence: while a key is set, the highest timestamp is written about once a minute
(:data:`PERSIST_INTERVAL_S`) and at exit to ``<key file>.timestamp`` or, without a key file, to
``<params file>.signing-timestamp`` (one decimal integer; no file without either option). At start our
timestamp is the later of the wall clock and the stored value plus :data:`PERSIST_INTERVAL_S` (what may
have been sent after the last write), so it never goes backwards across restarts, even without a clock.
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
import hmac
import logging
import os
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

log = logging.getLogger(__name__)

SIGNING_EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC, the origin of signing timestamps."""
TICKS_PER_S = 100_000
"""Signing timestamps count 10 us ticks."""
MAX_LAG_TICKS = 60 * TICKS_PER_S
"""A signed frame more than one minute behind our timestamp is rejected."""
KEY_LEN = 32
SIGNATURE_BLOCK_LEN = 13
"""link_id (1) + timestamp (6) + signature (6)."""
SIGNATURE_LEN = 6
PERSIST_INTERVAL_S = 60.0
MAX_STREAMS_PER_LINK = 256
ALWAYS_UNSIGNED = frozenset({mavlink2.MAVLINK_MSG_ID_RADIO_STATUS})
"""Accepted unsigned on a signed link (radio modems inject it without a key)."""
ENDPOINT_KINDS = ("udp-out", "udp-server", "serial")
_MIN_SIGNED_FRAME_LEN = mavlink2.HEADER_LEN_V2 + 2 + SIGNATURE_BLOCK_LEN


class SigningKeyError(ValueError):
    """A key (option, file or message) is malformed; the message names where it came from, never the key."""


def parse_key(text: str, what: str = "") -> bytes:
    """64 hexadecimal digits -> the 32-byte key. The error names ``what`` but never echoes the text."""
    digits = text.strip()
    where = f"{what}: " if what else ""
    if len(digits) != 2 * KEY_LEN:
        raise SigningKeyError(f"{where}expected {2 * KEY_LEN} hexadecimal digits (a {KEY_LEN}-byte key), "
                              f"got {len(digits)} characters")
    try:
        key = bytes.fromhex(digits)
    except ValueError:
        raise SigningKeyError(f"{where}expected {2 * KEY_LEN} hexadecimal digits (0-9, a-f)") from None
    if not any(key):
        raise SigningKeyError(f"{where}an all-zero key means 'signing off'; use a random key")
    return key


def load_key_file(path: Path) -> bytes | None:
    """The key in ``path`` (64 hex digits), or None if the file does not exist. Raises SigningKeyError."""
    try:
        text = path.read_text(encoding="ascii")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(f"signing key file {path}: cannot read it: {exc}") from None
    key = parse_key(text, f"signing key file {path}")
    with contextlib.suppress(OSError):
        if path.stat().st_mode & 0o077:
            log.warning("signing key file %s is readable by other users (chmod 600 it)", path)
    return key


def _write_atomic(path: Path, text: str, mode: int) -> None:
    """Temporary file in the same directory, fsync, os.replace: the old or the new file, never half."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def save_key_file(path: Path, key: bytes | None) -> None:
    """Write the key (mode 0600), or remove the file for None. Raises OSError."""
    if key is None:
        path.unlink(missing_ok=True)
    else:
        _write_atomic(path, key.hex() + "\n", 0o600)


def load_timestamp(path: Path) -> int | None:
    """The stored timestamp (ticks), or None if missing or unreadable (logged)."""
    try:
        text = path.read_text(encoding="ascii").strip()
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        log.warning("signing timestamp file %s: cannot read it (%s); using the wall clock", path, exc)
        return None
    if not text.isdigit():
        log.warning("signing timestamp file %s: expected one decimal integer; using the wall clock", path)
        return None
    return int(text)


def save_timestamp(path: Path, timestamp: int) -> None:
    """Raises OSError."""
    _write_atomic(path, f"{timestamp}\n", 0o644)


def timestamp_at(unix_s: float) -> int:
    """Signing timestamp (10 us ticks since 2015-01-01) of a Unix time in seconds."""
    return max(0, int((unix_s - SIGNING_EPOCH_UNIX_S) * TICKS_PER_S))


def frame_signature(key: bytes, signed_part: bytes | bytearray) -> bytes:
    """The 6-byte signature of a frame. ``signed_part`` is the frame up to the signature: header, payload,
    CRC, link_id and timestamp (``frame[:-6]``)."""
    return hashlib.sha256(key + bytes(signed_part)).digest()[:SIGNATURE_LEN]


def is_signed(frame: bytes | bytearray) -> bool:
    """A MAVLink 2 frame with the SIGNED incompat flag (MAVLink 1 frames are never signed)."""
    return len(frame) > 2 and frame[0] == mavlink2.PROTOCOL_MARKER_V2 and bool(
        frame[2] & mavlink2.MAVLINK_IFLAG_SIGNED)


def signature_block(frame: bytes | bytearray) -> tuple[int, int, bytes]:
    """(link_id, timestamp, signature) of a signed frame."""
    return frame[-13], int.from_bytes(frame[-12:-6], "little"), bytes(frame[-6:])


def endpoint_selected(selectors: Iterable[str], kind: str, name: str) -> bool:
    """True if a selector is the endpoint's kind (``udp-out``, ``udp-server``, ``serial``) or its full name
    (``udp-out:127.0.0.1:14550``, ``serial:/dev/ttyUSB0``, ...)."""
    return any(s in (kind, name) for s in selectors)


class Rejection(enum.Enum):
    """Why a frame was dropped on a signed link."""

    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "timestamp not newer than the stream's last"
    STALE = "timestamp more than 1 minute behind ours"


@dataclass(slots=True)
class SigningStats:
    signed: int = 0
    """Signed frames accepted."""
    unsigned_allowed: int = 0
    """Unsigned frames accepted by policy (RADIO_STATUS, --signing-allow-unsigned)."""
    unsigned: int = 0
    bad_signature: int = 0
    replay: int = 0
    stale: int = 0

    @property
    def rejected(self) -> int:
        return self.unsigned + self.bad_signature + self.replay + self.stale

    def count(self, reason: Rejection) -> None:
        if reason is Rejection.UNSIGNED:
            self.unsigned += 1
        elif reason is Rejection.BAD_SIGNATURE:
            self.bad_signature += 1
        elif reason is Rejection.REPLAY:
            self.replay += 1
        else:
            self.stale += 1

    def add(self, other: SigningStats) -> None:
        self.signed += other.signed
        self.unsigned_allowed += other.unsigned_allowed
        self.unsigned += other.unsigned
        self.bad_signature += other.bad_signature
        self.replay += other.replay
        self.stale += other.stale


class LinkSigning:
    """Signing on one link: outgoing through pymavlink's signer (``state`` is the link's sending
    ``MAVLink.signing``; this object owns its timestamp), incoming checked by :meth:`check`."""

    def __init__(self, key: bytes, link_id: int, start_timestamp: int, allow_unsigned: bool,
                 clock_ticks: Callable[[], int], state: mavlink2.MAVLinkSigning,
                 unsigned_ids: frozenset[int] = ALWAYS_UNSIGNED,
                 streams: dict[tuple[int, int, int], int] | None = None) -> None:
        if len(key) != KEY_LEN:
            raise SigningKeyError(f"signing key: expected {KEY_LEN} bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise ValueError(f"link_id must be 0..255, got {link_id}")
        self._key = key
        self._clock = clock_ticks
        self._state = state
        self.allow_unsigned = allow_unsigned
        self.unsigned_ids = unsigned_ids
        """Message ids accepted unsigned even without ``allow_unsigned``."""
        self.link_id = link_id
        self.stats = SigningStats()
        self.reported: set[Rejection] = set()
        """Reasons already logged for this link (each is logged once, then counted)."""
        self._streams: dict[tuple[int, int, int], int] = {} if streams is None else streams
        """Last accepted timestamp per (sysid, compid, link_id) stream (shared by the links of a manager)."""
        state.secret_key = key
        state.link_id = link_id
        state.timestamp = max(int(state.timestamp), start_timestamp)
        state.sign_outgoing = True
        state.allow_unsigned_callback = None

    def __repr__(self) -> str:  # never the key
        return f"LinkSigning(link_id={self.link_id}, timestamp={self.timestamp})"

    @property
    def timestamp(self) -> int:
        """Our timestamp on this link: the next outgoing frame carries at least this value."""
        return int(self._state.timestamp)

    def before_send(self) -> None:
        """Raise the outgoing timestamp to the wall clock (pymavlink adds 1 per signed frame)."""
        now = self._clock()
        if now > self._state.timestamp:
            self._state.timestamp = now

    def disable(self) -> None:
        """Stop signing outgoing frames (the key was cleared or replaced)."""
        st = self._state
        st.secret_key = None
        st.sign_outgoing = False

    def check(self, frame: bytes | bytearray, msg_id: int, src_system: int, src_component: int) -> Rejection | None:
        """None to accept the frame (the whole frame as received), else why it is rejected (module docstring)."""
        stats = self.stats
        if not is_signed(frame):
            if self.allow_unsigned or msg_id in self.unsigned_ids:
                stats.unsigned_allowed += 1
                return None
            stats.unsigned += 1
            return Rejection.UNSIGNED
        reason = self._check_signed(frame, src_system, src_component)
        if reason is None:
            stats.signed += 1
        else:
            stats.count(reason)
        return reason

    def _check_signed(self, frame: bytes | bytearray, src_system: int, src_component: int) -> Rejection | None:
        if len(frame) < _MIN_SIGNED_FRAME_LEN:
            return Rejection.BAD_SIGNATURE
        link_id, ts, sig = signature_block(frame)
        if not hmac.compare_digest(frame_signature(self._key, frame[:-SIGNATURE_LEN]), sig):
            return Rejection.BAD_SIGNATURE
        stream = (src_system, src_component, link_id)
        streams = self._streams
        last = streams.get(stream)
        if last is not None and ts <= last:
            return Rejection.REPLAY
        ours = max(self.timestamp, self._clock())
        if ts + MAX_LAG_TICKS < ours:
            return Rejection.STALE
        if last is None and len(streams) >= MAX_STREAMS_PER_LINK:
            del streams[min(streams, key=streams.__getitem__)]
        streams[stream] = ts
        if ts > self._state.timestamp:
            self._state.timestamp = ts
        return None


@dataclass(frozen=True)
class SigningOptions:
    """What the command line says about signing (``python -m autopilot --help``)."""

    key: bytes | None = field(default=None, repr=False)
    """From --signing-key; wins over the key file's content."""
    key_file: Path | None = None
    timestamp_file: Path | None = None
    allow_unsigned: bool = False
    signed_links: tuple[str, ...] = ENDPOINT_KINDS
    """Endpoints (kinds or names) whose links sign and verify while a key is set."""
    secure_links: tuple[str, ...] = ("serial",)
    """Endpoints (kinds or names) on which SETUP_SIGNING is accepted."""

    def __post_init__(self) -> None:
        if self.key is not None and len(self.key) != KEY_LEN:
            raise SigningKeyError(f"signing key: expected {KEY_LEN} bytes, got {len(self.key)}")

    @staticmethod
    def default_timestamp_file(key_file: Path | None, params_file: Path | None) -> Path | None:
        if key_file is not None:
            return key_file.with_name(key_file.name + ".timestamp")
        if params_file is not None:
            return params_file.with_name(params_file.name + ".signing-timestamp")
        return None


class SigningManager:
    """The key, the timestamp floor and its persistence; hands out a :class:`LinkSigning` per link."""

    def __init__(self, options: SigningOptions, wall_clock: Callable[[], float] = time.time) -> None:
        self.options = options
        self._wall = wall_clock
        key = options.key
        self.key_source = "--signing-key" if key is not None else ""
        if key is None and options.key_file is not None:
            key = load_key_file(options.key_file)
            if key is not None:
                self.key_source = str(options.key_file)
        self._key = key
        self._floor = 0
        if options.timestamp_file is not None:
            stored = load_timestamp(options.timestamp_file)
            if stored is not None:
                self._floor = stored + int(PERSIST_INTERVAL_S * TICKS_PER_S)
        self._next_link_id = 0
        self._streams: dict[tuple[int, int, int], int] = {}
        self._next_persist_s: float | None = None
        self._last_logged_rejected = 0
        self.retired = SigningStats()
        """Counts of links whose signing state was replaced (key change) or that were forgotten."""

    def __repr__(self) -> str:  # never the key
        return f"SigningManager(active={self.active}, options={self.options!r})"

    @property
    def active(self) -> bool:
        return self._key is not None

    def ticks(self) -> int:
        """The wall clock as a signing timestamp."""
        return timestamp_at(self._wall())

    def is_secure(self, kind: str, name: str) -> bool:
        return endpoint_selected(self.options.secure_links, kind, name)

    def for_link(self, kind: str, name: str, state: mavlink2.MAVLinkSigning) -> LinkSigning | None:
        """The signing state of a new link on endpoint (kind, name), or None if it is not signed."""
        if self._key is None or not endpoint_selected(self.options.signed_links, kind, name):
            return None
        link_id = self._next_link_id
        self._next_link_id = (link_id + 1) & 0xFF
        unsigned_ids = ALWAYS_UNSIGNED
        if self.is_secure(kind, name):
            unsigned_ids = unsigned_ids | {mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING}
        return LinkSigning(self._key, link_id, max(self.ticks(), self._floor), self.options.allow_unsigned,
                           self.ticks, state, unsigned_ids, self._streams)

    def set_key(self, key: bytes | None, initial_timestamp: int, source: str) -> None:
        """A new key (None: signing off) from SETUP_SIGNING; saved to the key file if there is one. The
        caller re-attaches the links (:meth:`for_link`)."""
        if key is not None and len(key) != KEY_LEN:
            raise SigningKeyError(f"signing key from {source}: expected {KEY_LEN} bytes, got {len(key)}")
        if key != self._key:
            self._streams.clear()
        self._key = key
        self.key_source = source if key is not None else ""
        self._floor = max(self._floor, initial_timestamp)
        path = self.options.key_file
        if path is not None:
            try:
                save_key_file(path, key)
            except OSError as exc:
                log.error("signing: cannot %s key file %s: %s (the key is kept in memory only)",
                          "write" if key is not None else "remove", path, exc.strerror or exc)

    def note_timestamps(self, links: Iterable[LinkSigning]) -> int:
        """Raise the floor to the links' timestamps; the new floor."""
        for lk in links:
            self._floor = max(self._floor, lk.timestamp)
        return self._floor

    def poll(self, now_s: float, links: Iterable[LinkSigning]) -> None:
        """About once a minute (monotonic ``now_s``): persist the timestamp and log the rejection total."""
        if self._next_persist_s is None:
            self._next_persist_s = now_s + PERSIST_INTERVAL_S
            return
        if now_s < self._next_persist_s:
            return
        self._next_persist_s = now_s + PERSIST_INTERVAL_S
        links = list(links)
        self.save(links)
        total = SigningStats()
        total.add(self.retired)
        for lk in links:
            total.add(lk.stats)
        if total.rejected != self._last_logged_rejected:
            self._last_logged_rejected = total.rejected
            log.warning("signing: %d frames rejected so far (unsigned %d, bad signature %d, replayed %d, "
                        "stale %d); %d signed frames accepted", total.rejected, total.unsigned,
                        total.bad_signature, total.replay, total.stale, total.signed)

    def save(self, links: Iterable[LinkSigning]) -> None:
        """Persist the highest timestamp now (while a key is set and there is a timestamp file)."""
        path = self.options.timestamp_file
        floor = self.note_timestamps(links)
        if path is None or self._key is None:
            return
        try:
            save_timestamp(path, max(floor, self.ticks()))
        except OSError as exc:
            log.warning("signing: cannot save the timestamp to %s: %s", path, exc.strerror or exc)
