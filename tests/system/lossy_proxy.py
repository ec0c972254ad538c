"""A seeded lossy-link UDP proxy: drops, duplicates and reorders datagrams, each way on its own (issue 15).

A ground station talks to the proxy's port as if it were the vehicle's server port; the proxy forwards each
datagram to ``target`` from a socket of its own (so the vehicle learns the proxy as its peer) and sends the
vehicle's datagrams back to the last ground-station address it heard from. Per direction, each datagram is

  - dropped with probability ``loss``; otherwise
  - sent twice with probability ``duplicate`` (the copy right after the original); and
  - held back with probability ``reorder`` for a uniform ``reorder_delay_s`` interval, so later datagrams
    overtake it.

Decisions come from one seeded ``numpy.random.Generator`` per direction (spawned from ``SeedSequence(seed)``),
so the same seed and the same datagram order give the same decisions. Runs in a daemon thread; ``close()``
stops it. Loopback only.

    python tests/system/lossy_proxy.py --target 127.0.0.1:5760 --loss 0.25 --seed 1   # then: --connect udpout:...
"""

from __future__ import annotations

import argparse
import contextlib
import heapq
import itertools
import select
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

UP = 0
"""Ground station -> vehicle."""
DOWN = 1
"""Vehicle -> ground station."""


@dataclass
class DirectionStats:
    received: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0


@dataclass
class ProxyStats:
    up: DirectionStats = field(default_factory=DirectionStats)
    down: DirectionStats = field(default_factory=DirectionStats)


class LossyProxy:
    """See the module docstring. ``port`` is where the ground station connects (``udpout:127.0.0.1:PORT``)."""

    def __init__(self, target: tuple[str, int], *, loss: float = 0.0, duplicate: float = 0.0, reorder: float = 0.0,
                 reorder_delay_s: tuple[float, float] = (0.002, 0.02), seed: int = 0, listen_port: int = 0) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {p}")
        self.target = target
        self.loss, self.duplicate, self.reorder = loss, duplicate, reorder
        self.reorder_delay_s = reorder_delay_s
        up_seq, down_seq = np.random.SeedSequence(seed).spawn(2)
        self._rng = (np.random.default_rng(up_seq), np.random.default_rng(down_seq))
        self.stats = ProxyStats()
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", listen_port))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        self.port = int(self._front.getsockname()[1])
        self._gcs: tuple[str, int] | None = None
        self._held: list[tuple[float, int, int, bytes]] = []  # (due, order, direction, data)
        self._order = itertools.count()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"lossy-proxy-{self.port}", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self._front.close()
        self._back.close()

    def __enter__(self) -> LossyProxy:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def inject(self, direction: int, data: bytes) -> bool:
        """Send ``data`` as if it came through the link (UP: to the target from the proxy's own socket; DOWN: to
        the client, once it has been heard from). False when there is no client yet. Thread-safe (one sendto)."""
        if direction == DOWN and self._gcs is None:
            return False
        self._send(direction, data)
        return True

    # ------------------------------------------------------------------ the thread
    def _send(self, direction: int, data: bytes) -> None:
        with contextlib.suppress(OSError):
            if direction == UP:
                self._back.sendto(data, self.target)
            elif self._gcs is not None:
                self._front.sendto(data, self._gcs)

    def _forward(self, direction: int, data: bytes) -> None:
        rng = self._rng[direction]
        stats = self.stats.up if direction == UP else self.stats.down
        stats.received += 1
        drop, dup, hold, delay = rng.random(), rng.random(), rng.random(), rng.uniform(*self.reorder_delay_s)
        if drop < self.loss:
            stats.dropped += 1
            return
        copies = 2 if dup < self.duplicate else 1
        stats.duplicated += copies - 1
        if hold < self.reorder:
            stats.reordered += 1
            for _ in range(copies):
                heapq.heappush(self._held, (time.monotonic() + delay, next(self._order), direction, data))
            return
        for _ in range(copies):
            self._send(direction, data)

    def _release_due(self) -> float:
        """Send the held datagrams that are due; the seconds until the next one (or 0.1)."""
        now = time.monotonic()
        while self._held and self._held[0][0] <= now:
            _, _, direction, data = heapq.heappop(self._held)
            self._send(direction, data)
        return min(0.1, self._held[0][0] - now) if self._held else 0.1

    def _run(self) -> None:
        while not self._stop.is_set():
            wait = self._release_due()
            try:
                readable, _, _ = select.select([self._front, self._back], [], [], max(0.0, wait))
            except (OSError, ValueError):
                return
            for sock in readable:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self._front:
                    self._gcs = (str(addr[0]), int(addr[1]))
                    self._forward(UP, data)
                else:
                    self._forward(DOWN, data)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", default="127.0.0.1:5760", metavar="HOST:PORT", help="the vehicle's server port")
    ap.add_argument("--port", type=int, default=0, help="where ground stations connect (default: a free port)")
    ap.add_argument("--loss", type=float, default=0.25)
    ap.add_argument("--duplicate", type=float, default=0.05)
    ap.add_argument("--reorder", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    host, port = args.target.rsplit(":", 1)
    with LossyProxy((host, int(port)), loss=args.loss, duplicate=args.duplicate, reorder=args.reorder,
                    seed=args.seed, listen_port=args.port) as proxy:
        print(f"lossy proxy: connect to {proxy.url} (-> {args.target}); Ctrl-C stops", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            while True:
                time.sleep(1.0)
        print(f"stats: {proxy.stats}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
