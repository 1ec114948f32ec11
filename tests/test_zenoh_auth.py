"""Who may command: the credentials file, and a real router (its own process, on a free loopback port) enforcing it."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from zenoh_harness import eventually, free_tcp_endpoint

from comms.zenoh_auth import (
    ACL_LOG_FILTER, add_operator, apply_settings, bind_robot_logins, client_auth_settings, count_denials,
    create_credentials, default_credentials_path, load_credentials,
)
from comms.zenoh_config import build_config, open_session
from hrt.errors import UserInputError

ATTEMPTS = 2000


def test_the_credentials_file_and_the_dictionary_are_private_and_read_back(tmp_path):
    path = tmp_path / "m" / "credentials.json"
    made = create_credentials(path, "m", operators=("alice",), robots=("c1", "o1"))
    for file in (path, made.dictionary_file):
        assert stat.S_IMODE(file.stat().st_mode) == 0o600
    loaded = load_credentials(path)
    assert loaded.users == made.users and loaded.of_role("robot") == ("c1", "o1") and loaded.of_role("operator") == ("alice",)
    passwords = [u.password for u in loaded.users.values()]
    assert len(set(passwords)) == len(passwords) and all(len(p) >= 24 for p in passwords)
    lines = made.dictionary_file.read_text().splitlines()
    assert f"alice:{loaded.users['alice'].password}" in lines and len(lines) == len(loaded.users)
    password = add_operator(path, "bob")
    again = load_credentials(path)
    assert again.users["bob"].role == "operator" and again.users["bob"].password == password
    assert f"bob:{password}" in made.dictionary_file.read_text().splitlines()
    assert again.users["alice"] == loaded.users["alice"]


def test_bad_credentials_files_get_one_line(tmp_path):
    path = tmp_path / "credentials.json"
    with pytest.raises(UserInputError, match="does not exist"):
        load_credentials(path)
    path.write_text("{nope")
    os.chmod(path, 0o600)
    with pytest.raises(UserInputError, match="is not JSON"):
        load_credentials(path)
    path.write_text(json.dumps({"mission": "m", "dictionary_file": "x", "users": {"a": {"role": "king", "password": "p"}}}))
    with pytest.raises(UserInputError, match="user 'a' needs a role"):
        load_credentials(path)
    path.write_text(json.dumps({"mission": "m", "users": {}}))
    with pytest.raises(UserInputError, match="missing field 'dictionary_file'"):
        load_credentials(path)
    create_credentials(path, "m")
    os.chmod(path, 0o644)
    with pytest.raises(UserInputError, match="readable by others"):
        load_credentials(path)
    os.chmod(path, 0o600)
    with pytest.raises(UserInputError, match="already in"):
        add_operator(path, "operator")
    with pytest.raises(UserInputError, match="'nobody' is not in the mission's credentials"):
        client_auth_settings(load_credentials(path), "nobody")
    with pytest.raises(ValueError, match="named twice"):
        create_credentials(tmp_path / "x.json", "m", operators=("a",), robots=("a",))
    with pytest.raises(ValueError, match="at least one operator"):
        create_credentials(tmp_path / "y.json", "m", operators=())


def test_the_default_credentials_path_follows_the_state_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("HRT_STATE_DIR", str(tmp_path))
    assert default_credentials_path("m1") == tmp_path / "m1" / "credentials.json"


ROUTER = textwrap.dedent("""
    import sys, zenoh
    zenoh.init_log_from_env_or("error")
    from comms.zenoh_auth import apply_settings, load_credentials, router_auth_settings
    from comms.zenoh_config import build_config, open_session
    config = apply_settings(build_config(mode="router", listen=[sys.argv[2]]), router_auth_settings(load_credentials(sys.argv[1])))
    with open_session(config):
        print("ready", flush=True)
        sys.stdin.readline()
""")


@pytest.fixture
def router(tmp_path):
    """A mission router in its own process, its ACL log on stdout; yields (endpoint, credentials, stderr lines)."""
    credentials = create_credentials(tmp_path / "credentials.json", "m", operators=("alice",), robots=("c1", "intruder"))
    # and two robot processes' own logins, as hrt mission binds them: robot-c7 for c7 and c8, robot-c9 for c9
    credentials = bind_robot_logins(credentials.path, [["c7", "c8"], ["c9"]])
    endpoint = free_tcp_endpoint()
    process = subprocess.Popen([sys.executable, "-c", ROUTER, str(credentials.path), endpoint], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "RUST_LOG": ACL_LOG_FILTER})
    log: list[str] = []  # Zenoh's log goes to the process's stdout
    reader = threading.Thread(target=lambda: log.extend(process.stdout), daemon=True)
    reader.start()
    try:
        eventually(lambda: "ready\n" in log or process.poll() is not None)
        assert "ready\n" in log, "".join(log)
        yield endpoint, credentials, log
    finally:
        process.stdin.close()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        reader.join(timeout=5)


def put_all(session, keys, payload: bytes, times: int = 1) -> None:
    """Put ``payload`` on each of the mission's ``keys`` (relative to hrt/m/), ``times`` times each."""
    for key in keys:
        for _ in range(times):
            session.put(f"hrt/m/{key}", payload)


def session_as(endpoint, credentials, user):
    config = build_config(mode="client", connect=[endpoint])
    if user is not None:
        apply_settings(config, client_auth_settings(credentials, user))
    return open_session(config)


def test_only_an_operator_can_command_and_the_router_log_counts_every_refused_attempt(router):
    endpoint, credentials, log = router
    with pytest.raises(UserInputError, match="refused the session: is it secured"):
        session_as(endpoint, credentials, None).close()  # no credentials: no link at all
    received: list[str] = []
    with session_as(endpoint, credentials, "c1") as robot, \
            session_as(endpoint, credentials, "intruder") as intruder, \
            session_as(endpoint, credentials, "alice") as operator:
        subscriber = robot.declare_subscriber("hrt/m/robot/**", lambda s: received.append(str(s.key_expr)))
        states: list[str] = []
        watcher = operator.declare_subscriber("hrt/m/robot/*/state", lambda s: states.append(str(s.key_expr)))
        # robots may still publish what they publish (their state): the ACL lets it through
        eventually(lambda: states, pump=lambda: intruder.put("hrt/m/robot/intruder/state", b"{}"))
        received.clear()
        for target in ("c1", "all", "carrier"):
            for _ in range(ATTEMPTS // 2 if target == "c1" else ATTEMPTS // 4):
                intruder.put(f"hrt/m/robot/{target}/cmd", b'{"verb": "pause"}')
        operator.put("hrt/m/robot/c1/cmd", b'{"verb": "resume"}')  # sent after the attempts, on the same router
        eventually(lambda: "hrt/m/robot/c1/cmd" in received)
        assert received == ["hrt/m/robot/c1/cmd"]  # the operator's one, none of the 2000
        subscriber.undeclare()
        watcher.undeclare()
    eventually(lambda: sum(count_denials(log).values()) >= ATTEMPTS)
    denials = count_denials(log)
    puts = {key: n for (user, message, key), n in denials.items() if user == "intruder" and message == "put"}
    assert puts == {"hrt/m/robot/c1/cmd": 1000, "hrt/m/robot/all/cmd": 500, "hrt/m/robot/carrier/cmd": 500}
    # c1 and alice were refused nothing they sent; their subscriptions (hrt/m/robot/**, hrt/m/robot/*/state) make
    # the router weigh a put and a delete on the declared prefix hrt/m/robot once (no message was sent): that is
    # all the log has of them
    for user in ("c1", "alice"):
        assert {d: n for d, n in denials.items() if d[0] == user} in ({}, {(user, "put", "hrt/m/robot"): 1,
                                                                           (user, "delete", "hrt/m/robot"): 1})


def test_a_mission_secured_by_hand_with_hrt_credentials_refuses_a_robots_commands_and_its_router_counts_them(
        tmp_path):
    path = tmp_path / "drill.json"
    wrote = subprocess.run([sys.executable, "-m", "hrt.cli", "credentials", str(path), "--mission", "m"],
                           capture_output=True, text=True, timeout=60)
    assert wrote.returncode == 0, wrote.stderr
    assert f"python -m comms.router --listen tcp/0.0.0.0:7447 --credentials {path}" in wrote.stdout
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    credentials = load_credentials(path)
    assert {name: u.role for name, u in credentials.users.items() if u.role != "router"} == {
        "operator": "operator", "robot": "robot", "world": "world"}
    again = subprocess.run([sys.executable, "-m", "hrt.cli", "credentials", str(path), "--mission", "m"],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "exists: its logins stay as they are" in again.stderr
    assert load_credentials(path).users == credentials.users  # untouched
    endpoint = free_tcp_endpoint()
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}  # as a user starts it: no log settings
    router = subprocess.Popen([sys.executable, "-m", "comms.router", "--listen", endpoint, "--credentials", str(path)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        eventually(lambda: router.stdout.readline().strip() == "ready")
        with session_as(endpoint, credentials, "robot") as robot:
            for _ in range(50):
                robot.put("hrt/m/robot/all/cmd", b'{"verb": "pause"}')
            time.sleep(1.0)  # the router's summary of refusals is written a few times a second
    finally:
        router.terminate()
        said = router.communicate(timeout=10)[0]
    puts = {key: n for (user, message, key), n in count_denials(said.splitlines()).items()
            if user == "robot" and message == "put"}
    assert puts.get("hrt/m/robot/all/cmd") == 50, said[-2000:]


def test_counting_denials_reads_zenohs_trace_lines():
    lines = [
        "\x1b[2m2026-12-15T19:36:41Z\x1b[0m TRACE rx-1 zenoh::net::routing::interceptor::access_control: ab on "
        "Interface(lo)+Username(robot)+Transport(Tcp)+ab is unauthorized to Put (ingress) on hrt/m/robot/r1/cmd",
        "... Username(robot)+Transport(Tcp)+ab is unauthorized to Put (ingress) on hrt/m/robot/r1/cmd",
        "... Username(robot)+Transport(Tcp)+ab is unauthorized to Declare Subscriber (ingress) on hrt/x",
        "... Username(alice)+Transport(Tcp)+cd is authorized to Put (ingress) on hrt/m/robot/r1/cmd",
        "... Username(robot)+Transport(Tcp)+ab is unauthorized to Put (egress) on hrt/m/robot/r1/cmd",
    ]
    assert count_denials(lines) == {("robot", "put", "hrt/m/robot/r1/cmd"): 2, ("robot", "declare subscriber", "hrt/x"): 1}


def test_robots_and_the_world_still_do_what_they_need_under_the_access_rules(router):
    endpoint, credentials, _log = router
    with session_as(endpoint, credentials, "world") as world, session_as(endpoint, credentials, "c1") as robot, \
            session_as(endpoint, credentials, "alice") as operator:
        queryable = world.declare_queryable("hrt/m/world/constants", lambda q: q.reply(q.key_expr, b"constants"))
        alive: list[str] = []
        watch = operator.liveliness().declare_subscriber("hrt/m/alive/*", lambda s: alive.append(str(s.key_expr)),
                                                         history=True)
        token = robot.liveliness().declare_token("hrt/m/alive/c1")
        acks: list[bytes] = []
        ack_watch = operator.declare_subscriber("hrt/m/robot/c1/ack", lambda s: acks.append(s.payload.to_bytes()))
        eventually(lambda: "hrt/m/alive/c1" in alive)
        replies = [r.ok.payload.to_bytes() for r in robot.get("hrt/m/world/constants", timeout=5.0) if r.ok]
        assert replies == [b"constants"]
        eventually(lambda: acks, pump=lambda: robot.put("hrt/m/robot/c1/ack", b"ack"))
        for entity in (token, watch, ack_watch, queryable):
            entity.undeclare()


def test_hrt_console_logs_in_with_the_operators_credentials_and_refuses_a_robots(router):
    endpoint, credentials, _log = router
    hrt = [sys.executable, "-m", "hrt.cli", "console", "--connect", endpoint, "--credentials", str(credentials.path)]
    as_robot = subprocess.run([*hrt, "--operator", "c1"], input="", capture_output=True, text=True, timeout=60)
    assert as_robot.returncode == 2
    assert as_robot.stderr.strip().endswith(f"user 'c1' in {str(credentials.path)!r} is not an operator")
    as_operator = subprocess.run([*hrt, "--operator", "alice"], input="wait 0.1\n", capture_output=True, text=True,
                                 timeout=60)
    assert as_operator.returncode == 0, as_operator.stdout + as_operator.stderr
    assert "cannot reach" not in as_operator.stdout


def test_a_login_the_secured_router_refuses_is_named_as_such_not_as_a_router_that_is_not_running(router, tmp_path):
    endpoint, credentials, _log = router
    other = create_credentials(tmp_path / "other.json", "m")  # another mission's passwords
    for user, creds in ((None, credentials), ("robot", other)):
        with pytest.raises(UserInputError) as refused:
            session_as(endpoint, creds, user)
        assert str(refused.value).startswith(f"the Zenoh router at {endpoint} refused the session: is it secured?")
        assert "--credentials FILE and --user" in str(refused.value)


WORLD_ONLY = ("robot/c1/task", "robot/c1/fault", "team/assignment", "team/arbiter", "team/t0/awards", "world/score",
              "world/end", "world/start", "human/medic1/state")


@pytest.mark.parametrize("user, own_key", [("c1", "team/t0/bid"), ("alice", "robot/c1/cmd")])
def test_neither_a_robots_nor_an_operators_login_can_order_tasks_script_faults_form_teams_or_speak_for_the_world(
        router, user, own_key):
    endpoint, credentials, _log = router
    received: list[tuple[str, bytes]] = []
    with session_as(endpoint, credentials, "world") as world, session_as(endpoint, credentials, user) as other, \
            session_as(endpoint, credentials, "c1") as watcher:
        watch = watcher.declare_subscriber("hrt/m/**", lambda s: received.append((str(s.key_expr),
                                                                                   s.payload.to_bytes())))
        # what this login does put still goes through (so the silence below is the ACL's, not a lost link)
        eventually(lambda: (f"hrt/m/{own_key}", b"other") in received,
                   pump=lambda: other.put(f"hrt/m/{own_key}", b"other"))
        put_all(other, WORLD_ONLY, b"other", times=20)
        put_all(world, WORLD_ONLY, b"world")
        eventually(lambda: {k for k, p in received if p == b"world"} == {f"hrt/m/{k}" for k in WORLD_ONLY})
        assert not [k for k, p in received if p == b"other" and k != f"hrt/m/{own_key}"]
        watch.undeclare()


def test_a_robot_processs_own_login_speaks_only_for_its_own_robots(router):
    endpoint, credentials, log = router
    assert credentials.robot_login(["c7", "c8"]) == "robot-c7" and credentials.robot_login(["c7"]) is None
    own = ["robot/c7/state", "robot/c8/ack", "robot/c8/tree", "team/t0/victims/c7", "team/t0/bid", "log"]
    others = ["robot/c9/state", "robot/c1/ack", "robot/c9/tree", "team/t0/victims/c9", "robot/c7/cmd",
              "robot/c7/task", "world/end"]
    received: list[tuple[str, bytes]] = []
    with session_as(endpoint, credentials, "robot-c7") as group, session_as(endpoint, credentials, "alice") as watcher:
        watch = watcher.declare_subscriber("hrt/m/**", lambda s: received.append((str(s.key_expr),
                                                                                   s.payload.to_bytes())))
        eventually(lambda: ("hrt/m/log", b"first") in received, pump=lambda: group.put("hrt/m/log", b"first"))
        put_all(group, others, b"spoof", times=10)
        put_all(group, own, b"own")
        eventually(lambda: {k for k, p in received if p == b"own"} == {f"hrt/m/{k}" for k in own})
        assert not [k for k, p in received if p == b"spoof"]
        watch.undeclare()
    eventually(lambda: sum(n for (user, _, _), n in count_denials(log).items() if user == "robot-c7") >= 70)
    refused = {key for (user, message, key), n in count_denials(log).items() if user == "robot-c7" and message == "put"}
    assert {f"hrt/m/{k}" for k in others} <= refused


def test_a_robot_processs_own_login_asks_rules_only_for_its_own_robots_and_still_what_every_robot_asks(router):
    endpoint, credentials, log = router
    asked: list[str] = []

    def answer(query):
        asked.append(str(query.key_expr))
        query.reply(query.key_expr, b"answer")

    with session_as(endpoint, credentials, "world") as world, \
            session_as(endpoint, credentials, "robot-c7") as group, session_as(endpoint, credentials, "c1") as shared:
        queryables = [world.declare_queryable(f"hrt/m/{key}", answer)
                      for key in ("world/rule/*", "world/constants", "world/sense", "world/start", "team/assignment")]

        def replies(session, key):
            return [r.ok.payload.to_bytes() for r in session.get(f"hrt/m/{key}", timeout=2.0) if r.ok]

        eventually(lambda: replies(group, "world/rule/c7") == [b"answer"])
        for key in ("world/rule/c8", "world/constants", "world/sense", "world/start", "team/assignment"):
            assert replies(group, key) == [b"answer"], key
        asked.clear()
        for key in ("world/rule/c9", "world/rule/c1", "world/rule/*", "world/rule/**"):
            assert replies(group, key) == [], key  # refused by the router: the world never hears it
        assert asked == []
        assert replies(shared, "world/rule/c9") == [b"answer"]  # the shared robot login may still ask for any
        for queryable in queryables:
            queryable.undeclare()
    eventually(lambda: any(user == "robot-c7" and message == "query" and key == "hrt/m/world/rule/c9"
                           for (user, message, key) in count_denials(log)))


def test_robot_logins_are_bound_again_for_the_groups_of_each_run(tmp_path):
    path = tmp_path / "credentials.json"
    create_credentials(path, "m", operators=("alice",))
    first = bind_robot_logins(path, [["c0", "c1"], ["o0"]])
    assert {n: u.robots for n, u in first.users.items() if u.robots} == {"robot-c0": ("c0", "c1"), "robot-o0": ("o0",)}
    assert load_credentials(path).users == first.users  # written back, and read back the same
    again = bind_robot_logins(path, [["c0", "c1"], ["o0"]])
    assert again.users == first.users  # the same groups: the same logins and passwords
    regrouped = bind_robot_logins(path, [["c0"], ["c1", "o0"]])
    assert {n: u.robots for n, u in regrouped.users.items() if u.robots} == {"robot-c0": ("c0",),
                                                                            "robot-c1": ("c1", "o0")}
    assert regrouped.users["robot-c0"].password != first.users["robot-c0"].password  # a new binding, a new password
    assert {"alice", "robot", "world", "router"} <= set(regrouped.users)  # everyone else stays
    assert "robot-c0:" in (tmp_path / "credentials.users").read_text()


def test_the_routers_log_summary_keeps_refusals_counted_and_drops_allowed_messages():
    from comms.zenoh_auth import AclLogSummary

    target = "zenoh::net::routing::interceptor::access_control"
    summary = AclLogSummary()
    lines = [
        f"\x1b[2mT\x1b[0m \x1b[35mTRACE\x1b[0m rx-1 \x1b[2m{target}\x1b[0m: ab on Interface(lo)+Username(robot)+"
        "Transport(Tcp)+ab is unauthorized to Put (ingress) on hrt/m/robot/all/cmd",
        f"T TRACE rx-1 {target}: ab on Username(robot)+ab is unauthorized to Put (ingress) on hrt/m/robot/all/cmd",
        f"T TRACE rx-1 {target}: ab on Username(robot)+ab is unauthorized to Put (ingress) on hrt/m/robot/c1/cmd",
        f"T TRACE rx-1 {target}: cd on Username(alice)+cd is authorized to Put (ingress) on hrt/m/robot/c1/cmd",
        f"T TRACE rx-1 {target}: ACL (egress): caching permissions for `hrt/m/robot/c1/cmd` ...",
        "ready",
        "T WARN zenoh::net::runtime: something to say",
    ]
    passed = [out for line in lines if (out := summary.feed(line)) is not None]
    assert passed == ["ready", "T WARN zenoh::net::runtime: something to say"]
    written = summary.summary()
    assert written == ["refused user=robot message=put flow=ingress key=hrt/m/robot/all/cmd count=2",
                       "refused user=robot message=put flow=ingress key=hrt/m/robot/c1/cmd count=1"]
    assert summary.summary() == []  # counts since the last summary
    assert count_denials(written + lines[:1]) == {("robot", "put", "hrt/m/robot/all/cmd"): 3,
                                                  ("robot", "put", "hrt/m/robot/c1/cmd"): 1}
