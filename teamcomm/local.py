"""Team messages between robots in one process (headless games), through the same radio.

`LocalTeamAir` stands for the network: an endpoint's published bytes reach every endpoint of the
same team and match at once, like the Zenoh subscription `<prefix>/<match>/team/<team>/*` (the
sender's own copy is skipped by the endpoint, as with Zenoh's echo). Everything else - send policy,
encoding, the radio's fates, delivery ticks, corruption, decoding - is `TeamEndpoint`'s, the code
a match runs.
"""

from __future__ import annotations

from collections.abc import Iterable

from teamcomm.budget import SendPolicy
from teamcomm.endpoint import DEFAULT_TEAMMATE_TIMEOUT_S, TeamEndpoint
from teamcomm.radio import Radio, RadioConfig


class LocalTeamAir:
    """The in-process network of one match: who listens to which team."""

    def __init__(self) -> None:
        self._listeners: dict[str, list[TeamEndpoint]] = {}
        self._inspections: dict[str, dict] = {}

    def join(self, endpoint: TeamEndpoint) -> None:
        self._listeners.setdefault(endpoint.subscription_key, []).append(endpoint)
        # the same bytes reach every teammate: their header and body are inspected once
        endpoint.inspections = self._inspections.setdefault(endpoint.subscription_key, {})

    def publish(self, subscription_key: str, key: str, data: bytes) -> None:
        for ep in self._listeners.get(subscription_key, ()):
            ep.arrive(key, data)


class LocalTeamEndpoint(TeamEndpoint):
    """A robot's team messages carried by a `LocalTeamAir`."""

    def __init__(
        self,
        air: LocalTeamAir,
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
        sender_fates: bool = True,
    ):
        super().__init__(match, team, player, radio, policy, teammates=teammates, players_per_team=players_per_team,
                         teammate_timeout_s=teammate_timeout_s, prefix=prefix, sender_fates=sender_fates)
        self.air = air
        air.join(self)

    def _publish(self, data: bytes) -> None:
        self.air.publish(self.subscription_key, self.key, data)

    def close(self) -> None:
        """Nothing to release (the channel's interface)."""
