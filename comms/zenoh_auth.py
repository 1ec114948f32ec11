"""Who may command: a mission's credentials, and the Zenoh router and client config that enforce them.

Zenoh does the enforcing (STACK.md measured both on the embedded Python router):

* **user/password authentication** (``transport/auth/usrpwd``): the router holds a dictionary file of
  ``user:password`` lines; a session without a listed user and its password cannot open a link to it
  (``zenoh.open`` fails with "Unable to connect").
* **access control** (``access_control``, ``default_permission: "deny"``): every authenticated user may declare
  subscribers, queryables and liveliness tokens, query and reply, and receive anything under ``hrt/**``; only
  users of role ``operator`` may *put* on ``hrt/*/robot/*/cmd``. Every role may put only on the keys it
  publishes (:data:`OPERATOR_PUT_KEYS`, :data:`ROBOT_PUT_KEYS`, :data:`WORLD_PUT_KEYS`; a router, linking to
  another, anything): a robot's login cannot command; neither a robot's nor an operator's can order tasks,
  script faults, form teams or speak for the world (end the mission, say the score). A robot login bound to
  robots (:func:`bind_robot_logins`, one per robot process of ``hrt mission``) may put only those robots' own
  keys (:func:`bound_robot_put_keys`), and ask only :data:`ROBOT_QUERY_KEYS` and those robots' own rules
  (``world/rule/<id>``, :func:`bound_robot_query_keys`). A denied put or query is dropped by the router: no
  node ever sees it (the asker's query ends with no reply).

The mission's credentials live in one JSON file, mode 0600 (:func:`create_credentials`, :func:`load_credentials`,
:func:`add_operator`), beside the router's dictionary file (also 0600)::

    {"mission": "default", "dictionary_file": "credentials.users",
     "users": {"operator": {"role": "operator", "password": "..."}, "world": {...}, "robot": {...}, "router": {...},
               "robot-c000": {"role": "robot", "password": "...", "robots": ["c000", "c001"]}}}

Config fragments: :func:`router_auth_settings` for the router (``hrt mission``'s embedded one, or an ordinary
router's JSON5 file) and :func:`client_auth_settings` for one user; :func:`apply_settings` inserts either into a
``zenoh.Config``. ACL settings are read when the router starts: a user added later needs a router restart.

What the operator can see of refused attempts: Zenoh reports each message the ACL refuses only in the router's
own log, at TRACE level of target :data:`ACL_LOG_TARGET` ("... Username(robot) ... is unauthorized to Put
(ingress) on hrt/m/robot/r1/cmd"), which also logs every allowed message. A router process started with
``RUST_LOG=`` :data:`ACL_LOG_FILTER` (and ``zenoh.init_log_from_env_or``) writes those lines to its stdout
(where zenoh-python's log goes); ``python -m comms.router`` keeps only the refusals of them
(:class:`AclLogSummary`: counts per user and key, a summary line for each a few times a second, so that the
log does not grow with every allowed message), and :func:`count_denials` reads either form into counts per
(user, message, key) that the launcher can publish as mission events. The router also weighs a prefix that a
session declares (a subscriber on ``hrt/m/robot/**`` logs one put and one delete on ``hrt/m/robot``, though nothing was sent): count the keys of interest, such as
those ending in ``/cmd``. A session without credentials leaves nothing in the router's log (the refusal is in the
handshake); its own ``zenoh.open`` fails.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import stat
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrt.errors import UserInputError
from hrt.keys import check_chunk

ROLES = ("operator", "robot", "world", "router")
ROUTER_USER = "router"
PASSWORD_BYTES = 24
ACL_LOG_TARGET = "zenoh::net::routing::interceptor::access_control"
ACL_LOG_FILTER = f"error,{ACL_LOG_TARGET}=trace"
STATE_DIR_ENV = "HRT_STATE_DIR"

# what robots put (keys relative to hrt/<mission>/): their state, tree and acks, their team's victim reports, bids
# and releases, what became of a person's request, and the log
ROBOT_PUT_KEYS: tuple[str, ...] = (
    "robot/*/state", "robot/*/tree", "robot/*/ack", "team/*/victims/*", "team/*/bid", "team/*/release",
    "human/*/reply", "log",
)
# what operators put (the console, the launcher's operator session, a tool logged in as one): commands, requests on
# a person's behalf, and the log (the launcher's count of the router's refusals)
OPERATOR_PUT_KEYS: tuple[str, ...] = ("robot/*/cmd", "human/*/request", "log")
# what the world service puts: task orders, scripted faults, every team key (awards, assignment, conflicts, the
# arbiter's records), the world's own keys, the people's states and replies, and the log
WORLD_PUT_KEYS: tuple[str, ...] = (
    "robot/*/task", "robot/*/fault", "team/**", "world/**", "human/**", "log",
)
_EVERYONE_MESSAGES = ("declare_subscriber", "declare_queryable", "query", "reply", "liveliness_token",
                      "declare_liveliness_subscriber", "liveliness_query")
# what a robot asks (queries, relative to hrt/<mission>/) besides the rules of its own robots (world/rule/<id>)
ROBOT_QUERY_KEYS: tuple[str, ...] = ("world/constants", "world/sense", "world/start", "team/assignment")


@dataclass(frozen=True)
class User:
    role: str
    password: str
    robots: tuple[str, ...] = ()  # a robot login bound to these robots: it may speak only for them (none: for any)


@dataclass(frozen=True)
class MissionCredentials:
    path: Path
    mission: str
    dictionary_file: Path
    users: Mapping[str, User]

    def of_role(self, role: str) -> tuple[str, ...]:
        return tuple(sorted(name for name, user in self.users.items() if user.role == role))

    def robot_login(self, robot_ids: Iterable[str]) -> str | None:
        """The robot login bound to exactly these robots (a process of them logs in as it), or None."""
        wanted = tuple(robot_ids)
        for name, user in sorted(self.users.items()):
            if user.role == "robot" and user.robots == wanted:
                return name
        return None

    def user(self, name: str) -> User:
        if name not in self.users:
            raise UserInputError(f"user {name!r} is not in the mission's credentials {str(self.path)!r} "
                                 f"(users: {', '.join(sorted(self.users))})")
        return self.users[name]


def default_credentials_path(mission: str) -> Path:
    """Where ``hrt mission`` keeps a mission's credentials: ``$HRT_STATE_DIR`` or ``~/.local/state/hrt``."""
    base = Path(os.environ.get(STATE_DIR_ENV) or Path.home() / ".local" / "state" / "hrt")
    return base / check_chunk(mission, "mission name") / "credentials.json"


def _password() -> str:
    return secrets.token_urlsafe(PASSWORD_BYTES)


def _write_private(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
        handle.write(text)
    os.chmod(path, 0o600)  # also when the file was there before with wider permissions


def _check_user(name: str) -> str:
    check_chunk(name, "user name")
    if ":" in name:
        raise ValueError(f"user name {name!r} cannot contain ':'")
    return name


def create_credentials(
    path: str | Path,
    mission: str,
    operators: Iterable[str] = ("operator",),
    robots: Iterable[str] = ("robot",),
    world: Iterable[str] = ("world",),
) -> MissionCredentials:
    """Write a new credentials file (0600) and the router's dictionary file beside it, with random passwords.

    Robots may share one user or have one each; every name must be unique across roles.
    """
    path = Path(path)
    users: dict[str, User] = {}
    for role, names in (("operator", operators), ("robot", robots), ("world", world), ("router", (ROUTER_USER,))):
        for name in names:
            if _check_user(name) in users:
                raise ValueError(f"user {name!r} is named twice")
            users[name] = User(role, _password())
    if not any(u.role == "operator" for u in users.values()):
        raise ValueError("a mission needs at least one operator")
    credentials = MissionCredentials(path, mission, path.with_suffix(".users"), users)
    _save(credentials)
    return credentials


def add_operator(path: str | Path, name: str) -> str:
    """Add operator ``name`` to the credentials at ``path`` (and the dictionary file); its new password.

    The router reads the dictionary and the access rules when it starts: restart the mission to let it in.
    """
    credentials = load_credentials(path)
    if _check_user(name) in credentials.users:
        raise UserInputError(f"user {name!r} is already in {str(credentials.path)!r}")
    password = _password()
    users = {**credentials.users, name: User("operator", password)}
    _save(MissionCredentials(credentials.path, credentials.mission, credentials.dictionary_file, users))
    return password


def bind_robot_logins(path: str | Path, groups: Iterable[Iterable[str]]) -> MissionCredentials:
    """One robot login per process of robots (``groups``: each process's robot ids), allowed to put only those
    robots' own keys (:func:`access_control`): a robot process cannot speak for a robot of another. The logins
    are named after their first robot (``robot-c000``), made with a new password when missing, and the bound
    logins of earlier runs that no group needs now are dropped. The shared ``robot`` login and every other user
    stay as they are. Written back to ``path`` (and the dictionary); the router reads both when it starts."""
    credentials = load_credentials(path)
    users = {name: u for name, u in credentials.users.items() if not (u.role == "robot" and u.robots)}
    for group in groups:
        robots = tuple(group)
        for robot_id in robots:
            check_chunk(robot_id, "robot id")
        name = _check_user(f"robot-{robots[0]}")
        if name in users:
            raise UserInputError(f"user {name!r} of {str(credentials.path)!r} is not a login of robots "
                                 f"{', '.join(robots)}; rename it")
        old = credentials.users.get(name)
        users[name] = User("robot", old.password if old is not None and old.robots == robots else _password(), robots)
    bound = MissionCredentials(credentials.path, credentials.mission, credentials.dictionary_file, users)
    if bound.users != credentials.users:
        _save(bound)
    return bound


def _save(credentials: MissionCredentials) -> None:
    document = {
        "mission": credentials.mission,
        "dictionary_file": credentials.dictionary_file.name,
        "users": {name: {"role": u.role, "password": u.password, **({"robots": list(u.robots)} if u.robots else {})}
                  for name, u in sorted(credentials.users.items())},
    }
    _write_private(credentials.dictionary_file,
                   "".join(f"{name}:{u.password}\n" for name, u in sorted(credentials.users.items())))
    _write_private(credentials.path, json.dumps(document, indent=2) + "\n")


def load_credentials(path: str | Path) -> MissionCredentials:
    """The credentials in ``path``; UserInputError naming the file and the problem."""
    path = Path(path)
    where = repr(str(path))
    try:
        mode = path.stat().st_mode
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserInputError(f"credentials file {where} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserInputError(f"cannot read credentials file {where}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise UserInputError(f"credentials file {where} is not JSON: {exc.msg} (line {exc.lineno})") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise UserInputError(f"credentials file {where} is readable by others (mode {stat.S_IMODE(mode):o}): chmod 600 it")
    try:
        users = {}
        for name, entry in document["users"].items():
            if entry["role"] not in ROLES or not isinstance(entry["password"], str) or not entry["password"]:
                raise ValueError(f"user {name!r} needs a role ({', '.join(ROLES)}) and a password")
            robots = entry.get("robots", [])
            if not isinstance(robots, list) or not all(isinstance(r, str) and r for r in robots):
                raise ValueError(f"user {name!r}: robots must be a list of robot ids")
            if robots and entry["role"] != "robot":
                raise ValueError(f"user {name!r}: only a robot login is bound to robots")
            users[_check_user(name)] = User(entry["role"], entry["password"],
                                            tuple(check_chunk(r, "robot id") for r in robots))
        dictionary = path.parent / str(document["dictionary_file"])
        mission = str(document["mission"])
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        detail = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
        raise UserInputError(f"bad credentials file {where}: {detail}") from None
    return MissionCredentials(path, mission, dictionary, users)


def _prefixed(keys: Iterable[str]) -> list[str]:
    return [f"hrt/*/{k}" for k in keys]


def bound_robot_put_keys(robot_ids: Iterable[str]) -> list[str]:
    """What a login bound to ``robot_ids`` may put: :data:`ROBOT_PUT_KEYS` with each robot's own keys named
    (its state, tree and acks, its victim reports); the team's bids and releases, a person's reply and the log
    are shared keys (the world checks who bids and serves from the message)."""
    own = [key for robot_id in robot_ids
           for key in (f"robot/{robot_id}/state", f"robot/{robot_id}/tree", f"robot/{robot_id}/ack",
                       f"team/*/victims/{robot_id}")]
    return own + [key for key in ROBOT_PUT_KEYS if not key.startswith(("robot/", "team/*/victims/"))]


def bound_robot_query_keys(robot_ids: Iterable[str]) -> list[str]:
    """What a login bound to ``robot_ids`` may ask: :data:`ROBOT_QUERY_KEYS` and the rules of its own robots
    (``world/rule/<id>``): a robot process cannot score a pick-up or a drop-off for another robot."""
    return list(ROBOT_QUERY_KEYS) + [f"world/rule/{robot_id}" for robot_id in robot_ids]


def access_control(credentials: MissionCredentials) -> dict[str, Any]:
    """The router's ``access_control`` section (see the module docstring for what it allows)."""
    def unbound(role: str) -> list[str]:
        return [name for name in credentials.of_role(role) if not credentials.users[name].robots]

    subjects = [{"id": role, "usernames": unbound(role)} for role in ROLES if unbound(role)]
    rules = [
        {"id": "operators put", "permission": "allow", "flows": ["ingress"], "messages": ["put", "delete"],
         "key_exprs": _prefixed(OPERATOR_PUT_KEYS)},
        {"id": "routers put", "permission": "allow", "flows": ["ingress"], "messages": ["put", "delete"],
         "key_exprs": ["hrt/**"]},
        {"id": "robots put", "permission": "allow", "flows": ["ingress"], "messages": ["put", "delete"],
         "key_exprs": _prefixed(ROBOT_PUT_KEYS)},
        {"id": "world puts", "permission": "allow", "flows": ["ingress"], "messages": ["put", "delete"],
         "key_exprs": _prefixed(WORLD_PUT_KEYS)},
        {"id": "receive", "permission": "allow", "flows": ["egress"], "messages": ["put", "delete"],
         "key_exprs": ["hrt/**"]},
        {"id": "declare and query", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": list(_EVERYONE_MESSAGES), "key_exprs": ["hrt/**"]},
        # a bound robot login: everything of the rule above but the queries it asks (its own rule below)
        {"id": "declare and answer", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": [m for m in _EVERYONE_MESSAGES if m != "query"], "key_exprs": ["hrt/**"]},
        {"id": "be asked", "permission": "allow", "flows": ["egress"], "messages": ["query"],
         "key_exprs": ["hrt/**"]},
    ]
    policies = []
    for subject in subjects:
        put_rule = {"operator": "operators put", "router": "routers put", "robot": "robots put",
                    "world": "world puts"}[subject["id"]]
        policies.append({"id": f"{subject['id']}s", "subjects": [subject["id"]],
                         "rules": [put_rule, "receive", "declare and query"]})
    for name in credentials.of_role("robot"):
        robots = credentials.users[name].robots
        if robots:  # a login bound to its robots: a subject, a put rule and a policy of its own
            subjects.append({"id": f"login-{name}", "usernames": [name]})
            rules.append({"id": f"{name} puts", "permission": "allow", "flows": ["ingress"],
                          "messages": ["put", "delete"], "key_exprs": _prefixed(bound_robot_put_keys(robots))})
            rules.append({"id": f"{name} asks", "permission": "allow", "flows": ["ingress"],
                          "messages": ["query"], "key_exprs": _prefixed(bound_robot_query_keys(robots))})
            policies.append({"id": f"login-{name}", "subjects": [f"login-{name}"],
                             "rules": [f"{name} puts", f"{name} asks", "receive", "declare and answer", "be asked"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def router_auth_settings(credentials: MissionCredentials) -> dict[str, Any]:
    """Config settings (key -> value) that make a router check every user and apply :func:`access_control`."""
    router = credentials.user(ROUTER_USER) if ROUTER_USER in credentials.users else User("router", _password())
    return {
        "transport/auth/usrpwd": {"dictionary_file": str(credentials.dictionary_file.resolve()),
                                  "user": ROUTER_USER, "password": router.password},
        "access_control": access_control(credentials),
    }


def client_auth_settings(credentials: MissionCredentials, user: str) -> dict[str, Any]:
    """Config settings that let a session log in to the mission's router as ``user``."""
    return {"transport/auth/usrpwd": {"user": user, "password": credentials.user(user).password}}


def apply_settings(config: Any, settings: Mapping[str, Any]) -> Any:
    """Insert ``settings`` into a ``zenoh.Config`` (returned for chaining)."""
    for key, value in settings.items():
        config.insert_json5(key, json.dumps(value))
    return config


_DENIED = re.compile(r"Username\((?P<user>[^)]*)\).* is unauthorized to (?P<message>[A-Za-z ]+?) \((?P<flow>\w+)\) on (?P<key>\S+)")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


_SUMMARY = re.compile(r"^refused user=(?P<user>\S*) message=(?P<message>[a-z ]+?) flow=(?P<flow>\w+) "
                      r"key=(?P<key>\S+) count=(?P<count>\d+)$")
_AUTHORIZED = " is authorized to "
_UNAUTHORIZED = " is unauthorized to "


def count_denials(lines: Iterable[str]) -> Counter[tuple[str, str, str]]:
    """(user, message, key) -> how many times the router's ACL refused it, from the router's log lines: Zenoh's
    own TRACE lines, or the summary lines of :class:`AclLogSummary` (what ``python -m comms.router`` writes)."""
    counts: Counter[tuple[str, str, str]] = Counter()
    for line in lines:
        summary = _SUMMARY.match(line) if line.startswith("refused ") else None
        if summary is not None:
            if summary["flow"] == "ingress":
                counts[(summary["user"], summary["message"], summary["key"])] += int(summary["count"])
            continue
        if _UNAUTHORIZED not in line:
            continue
        match = _DENIED.search(_ANSI.sub("", line))
        if match and match["flow"] == "ingress":
            counts[(match["user"], match["message"].lower(), match["key"])] += 1
    return counts


class AclLogSummary:
    """What a secured router keeps of Zenoh's access-control log: refusals counted, allowed messages dropped.

    Zenoh 1.10 logs every message the ACL weighs, allowed or refused, at TRACE level of one target
    (:data:`ACL_LOG_TARGET`; a log filter cannot tell them apart, and on a busy mission nearly every line is an
    allowed one). :meth:`feed` takes the log's lines: an allowed message's line is dropped (and the ACL's other TRACE lines), a refused
    one is counted per (user, message, flow, key), anything else (Zenoh's warnings and errors, the router's own lines)
    is passed on. :meth:`summary` gives the counts since the last call as ``refused user=U message=M flow=F
    key=K count=N`` lines, which :func:`count_denials` reads back: the log grows with the refused attempts'
    distinct keys per summary, not with the mission's traffic.
    """

    def __init__(self) -> None:
        self._counts: Counter[tuple[str, str, str, str]] = Counter()

    def feed(self, line: str) -> str | None:
        """The line to pass on (None: counted or dropped)."""
        if _AUTHORIZED in line:
            return None
        if _UNAUTHORIZED in line:
            match = _DENIED.search(_ANSI.sub("", line))
            if match:
                self._counts[(match["user"], match["message"].lower(), match["flow"], match["key"])] += 1
                return None
        if ACL_LOG_TARGET in line and " TRACE " in _ANSI.sub("", line):
            return None  # the ACL's other chatter (its cache of permissions per key)
        return line

    def summary(self) -> list[str]:
        lines = [f"refused user={user} message={message} flow={flow} key={key} count={n}"
                 for (user, message, flow, key), n in sorted(self._counts.items())]
        self._counts.clear()
        return lines
