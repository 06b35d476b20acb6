"""Secure mode: one Zenoh router per match, a user and password per process, access control deny-by-default.

The launcher (or `spl router`) generates a random password for every process of the match
(`write_credentials`) into the run folder's `secure/` (files readable by their owner only), and
runs the match's router with the user table and the access-control list of `access_control`:
nothing is allowed unless a rule grants it. Every process connects to the router as a Zenoh
client with its own user (`--credentials FILE`); a process with no or a wrong password cannot
open a session (the router refuses the handshake). What each user may do, under `spl/<match>/`:

| user | may publish | may receive |
|---|---|---|
| field-server | `sim/*/*/sensors`, `@truth/world`, `gc/clock`, `status`, `live/field/**` (and `gc/state` when it follows an external GameController); token `alive/field-server` | `sim/*/*/command`, `gc/reply`, `control/stop`; tokens `alive/**` |
| gamecontroller | `gc/state`, `gc/reply`, replies on `gc/command`; token `alive/gamecontroller` | `gc/clock`, `gc/return/*/*`, queries on `gc/command` (its queryable); token `alive/field-server` |
| agent-<team>-<player> | `sim/<team>/<player>/command`, `team/<team>/<player>`, `gc/return/<team>/<player>`, `live/<team>/<player>/**`; tokens `alive/agent/<team>/<player>`, `teamcomm-alive/<team>/<player>` | `sim/<team>/<player>/sensors`, `gc/state`, `team/<team>/*`, `@truth/world` (read only); tokens `alive/field-server`, `teamcomm-alive/<team>/*` |
| referee (`spl gc`, the manual referee) | queries on `gc/command` | the game controller's replies |
| the router's own session (launcher) | `control/*` | `status`, `gc/state`, `live/**` (the live view), tokens `alive/**` |

Every user may also learn where the subscribers are (`declare_subscriber` towards it on the
match prefix: the names of keys, never their data); without it a client's publisher sends
nowhere. The truth is the deliberate exception: an agent's simulator interface renders its
camera image from the whole world (every robot and the ball can be in view), so agents get a
read-only grant on `@truth/world` rather than eight per-robot copies of the same frame every
camera tick; an agent can read the truth but never publish it, and its logic never sees it (only
the interface's renderer and oracle perception do).

Users and passwords authenticate over plain TCP on loopback. Across machines the router should
listen on a `tls/` endpoint (TLS certificate and key of the router's host, `spl router --tls-*`):
passwords are then never sent in the clear and the traffic is encrypted.
"""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass

from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, Keys

SECURE_DIR = "secure"
REFEREE_USER = "referee"
"""The manual referee's user (`spl gc` in a secure match): it may only ask the game controller."""
USERS_FILE = "users.txt"
ROUTER_USER = "router"


class CredentialsError(ValueError):
    """A credentials file that is missing, unreadable or malformed."""


@dataclass(frozen=True)
class Credentials:
    """One process's Zenoh user and password, and the certificate of the authority that signed the
    router's TLS certificate (for a `tls/` router; empty on loopback TCP)."""

    user: str
    password: str
    root_ca: str = ""

    @classmethod
    def load(cls, path: str) -> "Credentials":
        try:
            with open(path) as fh:
                d = json.load(fh)
            user, password, root_ca = d["user"], d["password"], d.get("root_ca", "")
        except OSError as exc:
            raise CredentialsError(f"cannot read the credentials file {path}: {exc.strerror}") from None
        except (ValueError, KeyError, TypeError):
            raise CredentialsError(f"{path} is not a credentials file (JSON with user and password)") from None
        if not (isinstance(user, str) and isinstance(password, str) and isinstance(root_ca, str) and user and password):
            raise CredentialsError(f"{path} is not a credentials file (JSON with user and password)")
        if root_ca and not os.path.isfile(root_ca):
            raise CredentialsError(f"{path} names the certificate {root_ca}, which is not there")
        return cls(user, password, root_ca)


def user_of(process: str) -> str:
    """The Zenoh user of a process: `field-server`, `gamecontroller`, `agent-blue-2`."""
    if process in (FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, REFEREE_USER):
        return process
    team, _, player = process.partition("-")
    return f"agent-{team}-{player}"


def _write_private(path: str, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(text)


def write_credentials(run_dir: str, processes: list[str], root_ca: str = "") -> dict[str, str]:
    """Generate a password per process (and for the router) into `run_dir/secure/`; the path of
    each process's credentials file, by process name (`field-server`, `gamecontroller`, `blue-2`).
    The router's user table is `run_dir/secure/users.txt`. `root_ca`: the certificate clients
    check the router's TLS certificate against (written into every credentials file)."""
    folder = os.path.join(run_dir, SECURE_DIR)
    os.makedirs(folder, mode=0o700, exist_ok=True)
    table = []
    paths = {}
    for name in [ROUTER_USER, *processes]:
        user = ROUTER_USER if name == ROUTER_USER else user_of(name)
        password = secrets.token_urlsafe(24)
        table.append(f"{user}:{password}")
        path = os.path.join(folder, f"{name}.json")
        _write_private(path, json.dumps({"user": user, "password": password, **({"root_ca": root_ca} if root_ca else {})}))
        paths[name] = path
    _write_private(os.path.join(folder, USERS_FILE), "\n".join(table) + "\n")
    return paths


TEAM_LINK_PREFIX = "teamlink-"


@dataclass(frozen=True)
class TeamLinkCredentials:
    """A robot's user and password on its team's links (`spl match --hosts` with network faults),
    and the team's table of them (`user:password` a line), against which it checks a teammate
    that connects to it."""

    user: str
    password: str
    dictionary_file: str

    @classmethod
    def load(cls, path: str) -> "TeamLinkCredentials":
        try:
            with open(path) as fh:
                d = json.load(fh)
            user, password, table = d["user"], d["password"], d["dictionary_file"]
        except OSError as exc:
            raise CredentialsError(f"cannot read the team-link credentials file {path}: {exc.strerror}") from None
        except (ValueError, KeyError, TypeError):
            raise CredentialsError(f"{path} is not a team-link credentials file (JSON with user, password, dictionary_file)") from None
        if not all(isinstance(x, str) and x for x in (user, password, table)):
            raise CredentialsError(f"{path} is not a team-link credentials file (JSON with user, password, dictionary_file)")
        if not os.path.isfile(table):
            raise CredentialsError(f"{path} names the team's table {table}, which is not there")
        return cls(user, password, table)


def write_team_link_credentials(run_dir: str, agents: list[str]) -> dict[str, str]:
    """A password per robot for its team's links, apart from its router password, and one table
    per team (`secure/teamlink-<team>.txt`): the path of each robot's file, by robot name. A robot
    holds its team's table (it checks the teammates that connect to it), never the other team's,
    and no router password but its own."""
    folder = os.path.join(run_dir, SECURE_DIR)
    os.makedirs(folder, mode=0o700, exist_ok=True)
    paths = {}
    for team in sorted({a.partition("-")[0] for a in agents}):
        mates = [a for a in agents if a.startswith(team + "-")]
        table_path = os.path.join(folder, f"{TEAM_LINK_PREFIX}{team}.txt")
        rows = []
        for a in mates:
            user, password = user_of(a), secrets.token_urlsafe(24)
            rows.append(f"{user}:{password}")
            paths[a] = os.path.join(folder, f"{TEAM_LINK_PREFIX}{a}.json")
            _write_private(paths[a], json.dumps({"user": user, "password": password, "dictionary_file": table_path}))
        _write_private(table_path, "\n".join(rows) + "\n")
    return paths


def _rule(rule_id: str, messages: list[str], flows: list[str], keys: list[str]) -> dict:
    return {"id": rule_id, "messages": messages, "flows": flows, "permission": "allow", "key_exprs": keys}


def access_control(keys: Keys, agents: list[str], external_gc: bool = False) -> dict:
    """The access-control list of a match (Zenoh `access_control` configuration), deny by default.
    `external_gc`: the field server relays an external GameController's packets on `gc/state`."""
    p = keys.prefix
    rules: list[dict] = []
    subjects: list[dict] = []
    policies: list[dict] = []

    def grant(user: str, publish: list[str], receive: list[str], tokens: list[str], watch: list[str],
              extra: list[dict] | None = None) -> None:
        mine = [dict(r, id=f"{user} {r['id']}") for r in extra or []]
        if publish:
            mine.append(_rule(f"{user} publishes", ["put", "delete"], ["ingress"], publish))
        if receive:
            mine.append(_rule(f"{user} receives", ["put", "delete"], ["egress"], receive))
            mine.append(_rule(f"{user} subscribes", ["declare_subscriber"], ["ingress"], receive))
        if tokens:
            mine.append(_rule(f"{user} announces", ["liveliness_token"], ["ingress"], tokens))
        if watch:
            mine.append(_rule(f"{user} watches", ["declare_liveliness_subscriber", "liveliness_query"], ["ingress"], watch))
            mine.append(_rule(f"{user} sees", ["liveliness_token", "reply"], ["egress"], watch))
        mine.append(_rule(f"{user} learns subscribers", ["declare_subscriber"], ["egress"], [f"{p}/**", keys.truth]))
        rules.extend(mine)
        subjects.append({"id": user, "usernames": [user]})
        policies.append({"rules": [r["id"] for r in mine], "subjects": [user]})

    grant(user_of(FIELD_SERVER_ROLE),
          publish=[f"{p}/sim/*/*/sensors", keys.truth, keys.gc_clock, keys.status, f"{p}/live/field/**",
                   *([keys.game_state] if external_gc else [])],
          receive=[keys.all_commands(), keys.gc_reply, keys.stop],
          tokens=[keys.alive(FIELD_SERVER_ROLE)], watch=[keys.alive_all])
    grant(user_of(GAMECONTROLLER_ROLE),
          publish=[keys.game_state, keys.gc_reply], receive=[keys.gc_clock, keys.gc_returns],
          tokens=[keys.alive(GAMECONTROLLER_ROLE)], watch=[keys.alive(FIELD_SERVER_ROLE)],
          extra=[_rule("answers", ["declare_queryable", "reply"], ["ingress"], [keys.gc_command]),
                 _rule("is asked", ["query"], ["egress"], [keys.gc_command])])
    grant(user_of(REFEREE_USER), publish=[], receive=[], tokens=[], watch=[],
          extra=[_rule("asks", ["query"], ["ingress"], [keys.gc_command]),
                 _rule("hears", ["reply"], ["egress"], [keys.gc_command]),
                 _rule("finds the game controller", ["declare_queryable"], ["egress"], [keys.gc_command])])
    for name in agents:
        team, _, player = name.partition("-")
        grant(user_of(name),
              publish=[keys.command(team, int(player)), keys.team_message(team, int(player)), keys.gc_return(team, int(player)),
                       f"{p}/live/{team}/{player}/**"],
              receive=[keys.sensors(team, int(player)), keys.game_state, keys.team_messages(team), keys.truth],
              tokens=[keys.alive(f"agent/{team}/{player}"), f"{p}/teamcomm-alive/{team}/{player}"],
              watch=[keys.alive(FIELD_SERVER_ROLE), f"{p}/teamcomm-alive/{team}/*"])
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
