"""What the team links delivered in a match, from the receivers' logs (`/teamcomm`, side rx).

Each receiver logs, per teammate message, `delivered` (consumed, with its send and consumption
ticks) or `dropped` (the radio's `loss`/`burst`/`partition`, or `not_received`: a sequence number
that never physically arrived, seen as a gap). From those, per directed link in sequence order:

* delivery ratio: delivered / (delivered + dropped), originals only (no duplicate copies);
* loss bursts: lengths of the runs of consecutive sequence numbers lost on a link;
* latency: consumption tick − send tick, in ms (10 ms ticks; the radio's delay or the real
  network's, plus the wait for the receiver's next tick).

`after`: only messages sent from that simulated time on (a real network's faults start at the
kick-off). The same figures for the radio and for a real network, so they compare.
"""

from __future__ import annotations

import os
from collections import Counter, defaultdict

import numpy as np

from logs.reader import read_records
from teamcomm import events as _teamcomm_events  # noqa: F401 - the team-communication log schema
from teamcomm.events import DELIVERED, DROPPED, RX

TICK_MS = 10


def link_statistics(run_dir: str, agents: list[str], after: float = 0.0) -> dict:
    """Delivery ratio, loss-burst lengths and latency over every team link of these agents."""
    fates: dict[tuple[str, str], dict[int, tuple[str, int]]] = defaultdict(dict)
    reasons: Counter[str] = Counter()
    for agent in agents:
        path = os.path.join(run_dir, f"{agent}.mcap")
        if not os.path.exists(path):
            continue
        for _, ev in read_records(path, "teamcomm"):
            if ev.side != RX or ev.copy != 0 or ev.kind not in (DELIVERED, DROPPED) or ev.send_tick * TICK_MS / 1000.0 < after:
                continue
            link = fates[(ev.sender, ev.receiver)]
            if ev.sequence in link:
                continue
            link[ev.sequence] = (ev.kind, ev.tick - ev.send_tick)
            if ev.kind == DROPPED:
                reasons[ev.reason] += 1
    delivered = dropped = 0
    bursts: Counter[int] = Counter()
    latencies: list[int] = []
    for link in fates.values():
        run = 0
        for seq in sorted(link):
            kind, ticks = link[seq]
            if kind == DROPPED:
                dropped += 1
                run += 1
                continue
            delivered += 1
            latencies.append(ticks * TICK_MS)
            if run:
                bursts[run] += 1
            run = 0
        if run:
            bursts[run] += 1
    total = delivered + dropped
    lat = np.asarray(latencies, dtype=float)
    n_bursts = sum(bursts.values())
    return {
        "links": len(fates), "messages": total, "delivered": delivered, "dropped": dropped,
        "drop_reasons": dict(sorted(reasons.items())),
        "delivery_ratio": round(delivered / total, 4) if total else None,
        "burst_lengths": {str(k): bursts[k] for k in sorted(bursts)},
        "mean_burst": round(sum(k * v for k, v in bursts.items()) / n_bursts, 3) if n_bursts else 0.0,
        "longest_burst": max(bursts, default=0),
        "latency_ms": {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)), "max": float(lat.max())} if lat.size else {},
    }


__all__ = ["link_statistics"]
