"""Which peers are dead and which are only slow (no ROS: the executive's watchdog feeds it).

A peer is dead when it has been absent from the ROS graph for longer than
`missing_timeout`: a process that exits leaves the graph at once, a killed one when its
DDS lease runs out. A peer present in the graph whose topic has gone quiet for longer than
its timeout is slow -- a sim resetting a hard object, a CPU shared with other work -- and is
reported, never treated as dead: every call to it has its own timeout, which ends a
session that truly hangs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping


@dataclass
class Verdict:
    dead: list[str] = field(default_factory=list)       # peer names, each with why
    slow: list[str] = field(default_factory=list)


class PeerWatch:
    def __init__(self, peers: Iterable[str], missing_timeout: float,
                 topics: Mapping[str, tuple[str, float]] = ()):
        """topics: topic -> (the peer that publishes it, seconds of silence that make it slow)."""
        self.peers = list(peers)
        self.missing_timeout = float(missing_timeout)
        self.topics = dict(topics)
        self._missing_since: dict[str, float] = {}

    def reset(self) -> None:
        self._missing_since.clear()

    def check(self, now: float, present: Iterable[str], last_heard: Mapping[str, float]) -> Verdict:
        """now and last_heard (topic -> time of its last message; absent: none yet) on one
        monotonic clock; present: the node names in the graph."""
        present = set(present)
        v = Verdict()
        for peer in self.peers:
            if peer in present:
                self._missing_since.pop(peer, None)
                continue
            since = self._missing_since.setdefault(peer, now)
            if now - since > self.missing_timeout:
                v.dead.append(f"{peer} (absent from the ROS graph for {now - since:.0f} s)")
        for topic, (peer, timeout) in self.topics.items():
            heard = last_heard.get(topic)
            if heard is not None and peer in present and now - heard > timeout:
                v.slow.append(f"{peer} ({topic} silent for {now - heard:.0f} s)")
        return v
