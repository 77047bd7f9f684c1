"""Which peers are dead and which are only slow (no ROS: the executive's watchdog feeds it).

A peer is dead when
- it has been absent from the ROS graph for longer than `missing_timeout` (a process that
  exits leaves the graph at once, a killed one when its DDS lease runs out), or
- a topic it publishes has gone quiet for longer than its timeout AND it has not answered a
  ping (a request to its parameter service, which its executor answers even while a long
  callback runs) within `ping_timeout`: its process is gone though the graph still lists it.

A peer whose topic is quiet but which answers the ping is slow -- a sim resetting a hard
object, a CPU shared with other work -- and is reported, never treated as dead: every call
to it has its own timeout, which ends a session that truly hangs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping


@dataclass
class Verdict:
    dead: list[str] = field(default_factory=list)       # "<peer> (why)"
    slow: list[str] = field(default_factory=list)       # "<peer> (why)"
    ping: list[str] = field(default_factory=list)       # peers to ping now (silent, no ping under way)


class PeerWatch:
    def __init__(self, peers: Iterable[str], missing_timeout: float, ping_timeout: float = 2.0,
                 topics: Mapping[str, tuple[str, float]] = ()):
        """topics: topic -> (the peer that publishes it, seconds of silence before it is pinged)."""
        self.peers = list(peers)
        self.missing_timeout = float(missing_timeout)
        self.ping_timeout = float(ping_timeout)
        self.topics = dict(topics)
        self._missing_since: dict[str, float] = {}

    def reset(self) -> None:
        self._missing_since.clear()

    def check(self, now: float, present: Iterable[str], last_heard: Mapping[str, float],
              pinged: Mapping[str, float] = {}) -> Verdict:
        """All times on one monotonic clock. present: the node names in the graph;
        last_heard: topic -> time of its last message (absent: none yet); pinged: peer ->
        when a ping still unanswered was sent."""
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
            if heard is None or peer not in present or now - heard <= timeout:
                continue
            silent = f"{topic} silent for {now - heard:.0f} s"
            sent = pinged.get(peer)
            if sent is None:
                v.ping.append(peer)
                v.slow.append(f"{peer} ({silent})")
            elif now - sent > self.ping_timeout:
                v.dead.append(f"{peer} ({silent}, no answer to a ping for {now - sent:.0f} s)")
            else:
                v.slow.append(f"{peer} ({silent})")
        return v
