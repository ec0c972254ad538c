"""Round-trip time estimate and retransmission timeout for the ground station's protocol retries (pure: no clock).

Jacobson/Karels as in RFC 6298 §2: the first sample R gives SRTT = R, RTTVAR = R/2; each later sample R'
gives RTTVAR = (1 - beta) RTTVAR + beta |SRTT - R'| and SRTT = (1 - alpha) SRTT + alpha R' (alpha = 1/8,
beta = 1/4); RTO = SRTT + max(G, K RTTVAR) with K = 4, clamped to [min_rto_s, max_rto_s]. Karn's algorithm
(RFC 6298 §3): only answers to requests sent once are sampled (the caller decides; :meth:`sample`). After a
timeout the RTO backs off by ``backoff`` (RFC 6298 §5.5 doubles it; a radio link loses datagrams at random,
not from congestion, so the default is a gentler 1.5), until the next answer (:meth:`answered`, also to a
request sent again, which gives no sample) or the next sample resets it.

(The autopilot has its own copy, :mod:`autopilot.shell.rtt`: the ground station imports no autopilot code.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ALPHA = 1.0 / 8.0
BETA = 1.0 / 4.0
K = 4.0


@dataclass(slots=True)
class RttEstimator:
    """SRTT, RTTVAR and the current RTO (seconds); see the module docstring."""

    initial_rto_s: float
    min_rto_s: float = 0.003
    max_rto_s: float = 2.0
    granularity_s: float = 0.001
    """G: the clock and scheduling granularity (the vehicle answers each datagram as it arrives)."""
    backoff: float = 1.5
    srtt_s: float | None = None
    rttvar_s: float = 0.0
    samples: int = 0
    _backoff_factor: float = 1.0

    def __post_init__(self) -> None:
        if not (0 < self.min_rto_s <= self.max_rto_s and math.isfinite(self.max_rto_s)):
            raise ValueError(f"need 0 < min_rto_s <= max_rto_s, got {self.min_rto_s}, {self.max_rto_s}")
        if not self.initial_rto_s > 0:
            raise ValueError(f"initial_rto_s must be > 0, got {self.initial_rto_s}")
        if not self.backoff >= 1.0:
            raise ValueError(f"backoff must be >= 1, got {self.backoff}")

    def sample(self, rtt_s: float) -> None:
        """A measured round trip (of a request sent once: Karn); negative or non-finite samples are ignored."""
        if not (math.isfinite(rtt_s) and rtt_s >= 0.0):
            return
        if self.srtt_s is None:
            self.srtt_s = rtt_s
            self.rttvar_s = rtt_s / 2.0
        else:
            self.rttvar_s = (1.0 - BETA) * self.rttvar_s + BETA * abs(self.srtt_s - rtt_s)
            self.srtt_s = (1.0 - ALPHA) * self.srtt_s + ALPHA * rtt_s
        self.samples += 1
        self._backoff_factor = 1.0

    def answered(self) -> None:
        """An answer came (to any request): the link works, the backoff ends."""
        self._backoff_factor = 1.0

    def timed_out(self) -> None:
        """A request went unanswered: back off the RTO (reset by the next sample)."""
        self._backoff_factor = min(self._backoff_factor * self.backoff, self.max_rto_s / self.min_rto_s)

    @property
    def rto_s(self) -> float:
        """The retransmission timeout now: the initial one until the first sample, then SRTT + max(G, K RTTVAR)."""
        base = self.initial_rto_s if self.srtt_s is None else self.srtt_s + max(self.granularity_s, K * self.rttvar_s)
        return min(self.max_rto_s, max(self.min_rto_s, base) * self._backoff_factor)
