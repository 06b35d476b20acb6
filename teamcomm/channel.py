"""`TeamChannel`: one robot's team communication over Zenoh, through the seeded radio.

Used by an agent's environment interface (never by logic modules). Each robot publishes on its
own key `<prefix>/<match>/team/<team>/<player>` and subscribes to `<prefix>/<match>/team/<team>/*`.
The radio, the send policy, the codec and the delivery schedule are `teamcomm.endpoint.TeamEndpoint`'s;
this class adds the Zenoh publisher and subscriber (whose callback only enqueues bytes) and the
teammates' presence tokens.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable

import zenoh

from spl.intake import Rejections
from teamcomm.budget import SendPolicy
from teamcomm.endpoint import DEFAULT_TEAMMATE_TIMEOUT_S, TeamEndpoint, team_key
from teamcomm.radio import Radio, RadioConfig


PRESENCE_POLL_SECONDS = 1.0
"""s between queries of the teammates' presence tokens while waiting for them."""


class TeamChannel(TeamEndpoint):
    """One robot's team-message channel over Zenoh: publisher, subscriber, presence; see `TeamEndpoint`."""

    def __init__(
        self,
        session: zenoh.Session,
        match: str,
        team: str,
        player: int,
        radio: Radio | RadioConfig | None = None,
        policy: SendPolicy | None = None,
        *,
        teammates: Iterable[int] | None = None,
        players_per_team: int = 4,
        teammate_timeout_s: float = DEFAULT_TEAMMATE_TIMEOUT_S,
        prefix: str = "spl",
        rejections: Rejections | None = None,
    ):
        super().__init__(match, team, player, radio, policy, teammates=teammates, players_per_team=players_per_team,
                         teammate_timeout_s=teammate_timeout_s, prefix=prefix, rejections=rejections)
        self._present: set[int] = set()
        self._presence_changed = threading.Event()
        self._session = session
        # Blocking congestion control: a team message is never dropped by Zenoh itself (the
        # radio decides what is lost), which lockstep's wait_for relies on. Messages are small
        # and rare, so the queue does not fill in practice.
        self._publisher = session.declare_publisher(self.key, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self._subscriber = session.declare_subscriber(self.subscription_key, self._on_sample)
        # Declared after the subscriber: a teammate that sees this token also knows the subscriber.
        self.presence_key = f"{prefix}/{match}/teamcomm-alive/{team}/{player}"
        self._presence_head = f"{prefix}/{match}/teamcomm-alive/{team}/"
        self._presence_subscriber = session.liveliness().declare_subscriber(
            f"{prefix}/{match}/teamcomm-alive/{team}/*", self._on_presence, history=True
        )
        self._token = session.liveliness().declare_token(self.presence_key)
        self._closed = False

    # -- Zenoh callback (Zenoh thread): enqueue only ------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.arrive(str(sample.key_expr), sample.payload.to_bytes())

    def _on_presence(self, sample: zenoh.Sample) -> None:
        tail = str(sample.key_expr)[len(self._presence_head) :]
        if tail.isdigit():
            if sample.kind == zenoh.SampleKind.PUT:
                self._present.add(int(tail))
            else:
                self._present.discard(int(tail))
            self._presence_changed.set()

    def _publish(self, data: bytes) -> None:
        self._publisher.put(data)

    def teammates_present(self) -> set[int]:
        """Teammates whose channel is up (their liveliness token is seen), this robot excluded."""
        return set(self._present) - {self.player}

    def wait_for_teammates(self, players: Iterable[int] | None = None, timeout: float = 10.0) -> bool:
        """Wait (wall clock) until the channels of these teammates (default: all) are up, so that
        what this robot publishes from now on reaches them. False on timeout."""
        wanted = set(self.teammates if players is None else players) - {self.player}
        deadline = time.monotonic() + timeout
        while True:
            self._presence_changed.clear()
            if wanted <= self._present:
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            if not self._presence_changed.wait(min(left, PRESENCE_POLL_SECONDS)):
                # a token declared while this subscriber's history query was under way can be
                # missed by both: ask for the tokens that are alive now
                self._query_presence()

    def _query_presence(self) -> None:
        try:
            replies = self._session.liveliness().get(f"{self._presence_head}*", timeout=PRESENCE_POLL_SECONDS)
            for reply in replies:
                sample = getattr(reply, "ok", None)
                if sample is not None:
                    self._on_presence(sample)
        except zenoh.ZError:
            pass

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for entity in (self._token, self._presence_subscriber, self._subscriber, self._publisher):
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass

    def __enter__(self) -> TeamChannel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()




__all__ = ["TeamChannel", "TeamEndpoint", "team_key", "DEFAULT_TEAMMATE_TIMEOUT_S"]
