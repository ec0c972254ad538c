"""Transports to ground stations: UDP out, a UDP server that learns its peers, and a serial port.

Addressing (ARCHITECTURE.md, processes and links):

- :class:`UdpOutEndpoint` sends to a fixed ``HOST:PORT`` (``127.0.0.1:14550`` for QGroundControl and
  MAVProxy, ``127.0.0.1:14540+N`` for MAVSDK) from an ephemeral local port. A ground station listening
  there answers to that source port, so the socket also receives; each sender is a peer.
- :class:`UdpServerEndpoint` listens on ``BIND:PORT`` (``127.0.0.1:5760+10N``); any number of clients
  send to it, and each source address becomes a peer that is answered on its own.
- :class:`SerialEndpoint` is a serial port (pyserial; a telemetry radio, or a pseudo-terminal in tests),
  one peer. Writes are non-blocking through a bounded buffer: when the port cannot keep up, whole
  messages are dropped rather than stalling the loop. A port that fails is closed and reopened every
  ``reopen_interval_s``.

A peer is the pair (endpoint name, address) (:class:`Peer`); the MAVLink links on top of these
transports live in :mod:`autopilot.shell.gcs`. All sockets are non-blocking; nothing here waits.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import ipaddress
import logging
import os
import socket
import time
from dataclasses import dataclass

log = logging.getLogger(__name__)

Address = tuple[str, int] | None
"""A UDP (host, port), or None for a serial port (one peer)."""

_MAX_DATAGRAM = 65535
_SOCKET_BUFFER_BYTES = 1 << 20
_SERIAL_READ_BYTES = 4096
_SERIAL_BUFFER_LIMIT_BYTES = 64 * 1024


@dataclass(frozen=True, slots=True)
class Peer:
    """One ground-station link: an endpoint and the peer's address on it (hashable)."""

    endpoint: str
    address: Address

    def __str__(self) -> str:
        if self.address is None:
            return self.endpoint
        return f"{self.endpoint} <- {self.address[0]}:{self.address[1]}"


class EndpointError(OSError):
    """An endpoint cannot be opened; the message names it and what to change."""


def parse_host_port(text: str, what: str) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port). Raises ValueError naming ``what`` and the text."""
    host, sep, port_text = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"{what}: expected HOST:PORT, got {text!r}")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"{what}: port must be an integer, got {port_text!r} in {text!r}") from None
    if not 0 < port < 65536:
        raise ValueError(f"{what}: port must be 1..65535, got {port} in {text!r}")
    return host.strip("[]"), port


def parse_udp_url(text: str, what: str = "--out") -> tuple[str, int]:
    """``udp:HOST:PORT`` (or ``udpout:``, or bare ``HOST:PORT``) -> (host, port); ValueError names the text."""
    for prefix in ("udpout:", "udp:"):
        if text.startswith(prefix):
            return parse_host_port(text[len(prefix):], what)
    return parse_host_port(text, what)


def parse_serial_spec(text: str, default_baud: int = 57600) -> tuple[str, int]:
    """``DEVICE[:BAUD]`` -> (device, baud); ValueError names the text."""
    device, sep, baud_text = text.rpartition(":")
    if sep and baud_text.isdigit():
        baud = int(baud_text)
        if baud <= 0:
            raise ValueError(f"--serial: baud rate must be > 0, got {baud} in {text!r}")
        return device, baud
    if not text:
        raise ValueError("--serial: expected DEVICE[:BAUD], got an empty string")
    return text, default_baud


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _udp_socket(bind_host: str, bind_port: int, what: str) -> socket.socket:
    family = socket.AF_INET6 if ":" in bind_host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.bind((bind_host, bind_port))
    except OSError as exc:
        sock.close()
        hint = ""
        if exc.errno == errno.EADDRINUSE:
            hint = " (is another autopilot instance running? choose --instance N or another port)"
        raise EndpointError(exc.errno, f"{what}: cannot bind {bind_host}:{bind_port}: {exc.strerror}{hint}") from exc
    for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
        with contextlib.suppress(OSError):  # capped by the kernel; the default works too
            sock.setsockopt(socket.SOL_SOCKET, opt, _SOCKET_BUFFER_BYTES)
    sock.setblocking(False)
    return sock


class _UdpEndpoint:
    """Common receive/send of the two UDP endpoints."""

    name: str
    kind: str
    _sock: socket.socket

    def __init__(self) -> None:
        self.send_errors = 0
        self.sent_datagrams = 0
        self.received_datagrams = 0
        self._last_error_logged = ""

    def fileno(self) -> int | None:
        return self._sock.fileno()

    @property
    def local_address(self) -> tuple[str, int]:
        host, port = self._sock.getsockname()[:2]
        return (host, port)

    def receive(self, max_datagrams: int) -> list[tuple[Address, bytes]]:
        out: list[tuple[Address, bytes]] = []
        for _ in range(max_datagrams):
            try:
                data, addr = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # e.g. ECONNREFUSED reported for an earlier send
                if exc.errno in (errno.ECONNREFUSED, errno.EHOSTUNREACH, errno.ENETUNREACH):
                    continue
                log.warning("%s: receive failed: %s", self.name, exc)
                break
            out.append(((addr[0], addr[1]), data))
        self.received_datagrams += len(out)
        return out

    def send(self, address: Address, data: bytes) -> bool:
        if address is None:
            return False
        try:
            self._sock.sendto(data, address)
        except OSError as exc:
            self.send_errors += 1
            text = f"{exc.strerror or exc}"
            if text != self._last_error_logged:  # log each kind of failure once, count the rest
                self._last_error_logged = text
                log.warning("%s: send to %s:%d failed: %s (further failures counted)", self.name, address[0],
                            address[1], text)
            return False
        self.sent_datagrams += 1
        return True

    def fixed_addresses(self) -> tuple[Address, ...]:
        return ()

    def poll(self, now: float) -> None:
        return None

    def close(self) -> None:
        self._sock.close()


class UdpOutEndpoint(_UdpEndpoint):
    """Sends to a fixed target; peers that answer from any address are served too."""

    kind = "udp-out"

    def __init__(self, target: tuple[str, int], bind_host: str = "127.0.0.1") -> None:
        super().__init__()
        self.target = target
        self.name = f"udp-out:{target[0]}:{target[1]}"
        # Bound to the loopback address (ARCHITECTURE.md) unless the target is elsewhere, which
        # loopback could not reach: an --out to another host is the explicit request for that.
        host = bind_host if _is_loopback(target[0]) or not _is_loopback(bind_host) else "0.0.0.0"
        self._sock = _udp_socket(host, 0, self.name)

    def fixed_addresses(self) -> tuple[Address, ...]:
        return (self.target,)


class UdpServerEndpoint(_UdpEndpoint):
    """Listens on a port; every source address is a peer (as ArduPilot's 5760 + 10N)."""

    kind = "udp-server"

    def __init__(self, bind_host: str, port: int) -> None:
        super().__init__()
        self._sock = _udp_socket(bind_host, port, f"udp-server:{bind_host}:{port}")
        host, bound_port = self.local_address
        self.name = f"udp-server:{host}:{bound_port}"


class SerialEndpoint:
    """A serial port through pyserial, read and written without blocking (one peer, address None)."""

    kind = "serial"

    def __init__(self, device: str, baud: int, reopen_interval_s: float = 2.0) -> None:
        self.device = device
        self.baud = baud
        self.name = f"serial:{device}"
        self.reopen_interval_s = reopen_interval_s
        self.send_errors = 0
        self.dropped_bytes = 0
        self.sent_datagrams = 0
        self.received_datagrams = 0
        self._port: object | None = None
        self._fd: int | None = None
        self._out = bytearray()
        self._next_reopen = 0.0
        self._open(first=True)

    def _open(self, first: bool = False) -> None:
        import serial  # pyserial; imported here so that UDP-only runs do not need it loaded

        try:
            port = serial.Serial(self.device, self.baud, timeout=0, write_timeout=0, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            if first:
                raise EndpointError(errno.ENODEV, f"{self.name}: cannot open at {self.baud} baud: {exc}") from exc
            return
        fd = port.fileno()
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
        fcntl.fcntl(fd, fcntl.F_SETFL, flags | os.O_NONBLOCK)  # pyserial clears O_NONBLOCK; we want it
        self._port = port
        self._fd = fd
        if not first:
            log.info("%s: reopened", self.name)

    def _fail(self, what: str, exc: OSError) -> None:
        log.warning("%s: %s failed (%s); closing it, retrying every %.0f s", self.name, what, exc,
                    self.reopen_interval_s)
        self.close()
        self._next_reopen = time.monotonic() + self.reopen_interval_s

    def fileno(self) -> int | None:
        return self._fd

    def receive(self, max_datagrams: int) -> list[tuple[Address, bytes]]:
        if self._fd is None:
            return []
        try:
            data = os.read(self._fd, _SERIAL_READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError as exc:
            self._fail("read", exc)
            return []
        if not data:  # end of file: the other side went away
            self._fail("read", OSError(errno.EIO, "end of file"))
            return []
        self.received_datagrams += 1
        return [(None, data)]

    def send(self, address: Address, data: bytes) -> bool:
        if self._fd is None:
            self.dropped_bytes += len(data)
            return False
        if len(self._out) + len(data) > _SERIAL_BUFFER_LIMIT_BYTES:
            self.dropped_bytes += len(data)  # the port cannot keep up: drop whole messages
            return False
        self._out += data
        self.sent_datagrams += 1
        self._flush()
        return True

    def _flush(self) -> None:
        if self._fd is None or not self._out:
            return
        try:
            n = os.write(self._fd, self._out)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self.send_errors += 1
            self._fail("write", exc)
            return
        del self._out[:n]

    def fixed_addresses(self) -> tuple[Address, ...]:
        return (None,)

    def poll(self, now: float) -> None:
        """Flush pending output; reopen a failed port."""
        if self._fd is None:
            if now >= self._next_reopen:
                self._next_reopen = now + self.reopen_interval_s
                self._open()
            return
        self._flush()

    def close(self) -> None:
        port = self._port
        self._port = None
        self._fd = None
        self._out.clear()
        if port is not None:
            with contextlib.suppress(OSError):
                port.close()  # type: ignore[attr-defined]


Endpoint = UdpOutEndpoint | UdpServerEndpoint | SerialEndpoint
