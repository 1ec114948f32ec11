"""Zenoh configuration: the shared flags, hrt's defaults, one-line errors, and clients that meet through a router."""

from __future__ import annotations

import argparse
import json
import socket
import threading

import pytest

from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import (
    add_zenoh_arguments,
    build_config,
    client_config,
    config_from_args,
    embedded_router_config,
    open_session,
    validate_endpoint,
)
from hrt.clock import LockstepClock
from hrt.errors import UserInputError
from zenoh_harness import WAIT_S, Pose, Where, codec, eventually, free_tcp_endpoint


def value(config, key):
    return json.loads(config.get_json(key))


def parser() -> argparse.ArgumentParser:
    return add_zenoh_arguments(argparse.ArgumentParser(prog="hrt robot"))


@pytest.mark.parametrize(
    "endpoint",
    ["tcp/127.0.0.1:7447", "udp/0.0.0.0:1", "tls/router.example.org:65535", "quic/[::1]:7447",
     "tcp/localhost:7447#iface=lo", "unixsock-stream//tmp/hrt.sock"],
)
def test_well_formed_endpoints_pass_unchanged(endpoint):
    assert validate_endpoint(endpoint) == endpoint


@pytest.mark.parametrize(
    "endpoint, problem",
    [
        ("127.0.0.1:7447", "expected PROTOCOL/HOST:PORT"),
        ("http/127.0.0.1:80", "PROTOCOL one of tcp, udp, quic, tls, unixsock-stream"),
        ("tcp/127.0.0.1", "expected tcp/HOST:PORT"),
        ("tcp/:7447", "expected tcp/HOST:PORT"),
        ("tcp/127.0.0.1:0", "port must be 1-65535, got '0'"),
        ("tcp/127.0.0.1:65536", "port must be 1-65535, got '65536'"),
        ("tcp/127.0.0.1:http", "port must be 1-65535, got 'http'"),
        ("tcp/300.1.1.1:7447", "'300.1.1.1' is neither an IP address nor a host name"),
        ("tcp/bad host:7447", "'bad host' is neither an IP address nor a host name"),
        ("tcp/[::g]:7447", "[::g] is not an IPv6 address"),
        ("unixsock-stream/", "expected unixsock-stream/PATH"),
    ],
)
def test_a_malformed_endpoint_is_a_user_error_naming_it(endpoint, problem):
    with pytest.raises(UserInputError) as caught:
        validate_endpoint(endpoint)
    assert str(caught.value).startswith(f"malformed endpoint {endpoint!r}: ")
    assert problem in str(caught.value)


def test_the_flags_refuse_a_malformed_endpoint_or_mission_with_one_line(capsys):
    for argv in (["--connect", "tcp/127.0.0.1"], ["--mission", "a/b"]):
        with pytest.raises(SystemExit) as exit_:
            parser().parse_args(argv)
        assert exit_.value.code == 2
        error = capsys.readouterr().err.strip().splitlines()[-1]
        assert error.startswith("hrt robot: error: argument --")
        assert "malformed endpoint 'tcp/127.0.0.1'" in error or "bad mission name 'a/b'" in error


def test_without_flags_a_session_is_a_peer_with_multicast_off_and_a_short_lease():
    args = parser().parse_args([])
    assert args.mission == "default"
    config = config_from_args(args)
    assert value(config, "mode") == "peer"
    assert value(config, "scouting/multicast/enabled") is False
    assert value(config, "transport/link/tx/lease") == 1000
    assert value(config, "transport/link/tx/keep_alive") == 4


def test_flags_override_the_file_and_the_file_keeps_what_it_chose(tmp_path):
    path = tmp_path / "zenoh.json5"
    path.write_text("{ mode: 'router', scouting: { multicast: { enabled: true } },"
                    " transport: { link: { tx: { lease: 3000 } } } }")
    args = parser().parse_args(["--zenoh-config", str(path), "--connect", "tcp/10.0.0.1:7447",
                                "--connect", "tcp/10.0.0.2:7447", "--mode", "client"])
    config = config_from_args(args)
    assert value(config, "mode") == "client"
    assert value(config, "connect/endpoints") == ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]
    assert value(config, "scouting/multicast/enabled") is True
    assert value(config, "transport/link/tx/lease") == 3000
    assert value(config_from_args(parser().parse_args(["--zenoh-config", str(path)])), "mode") == "router"


def test_multicast_scouting_is_on_only_when_asked():
    args = parser().parse_args(["--multicast-scouting"])
    assert value(config_from_args(args), "scouting/multicast/enabled") is True


@pytest.mark.parametrize(
    "text, problem",
    [
        ("{ mode: 'peer', bogus: 1 }", "unknown field 'bogus' (line 1, column"),
        ("{ mode: 'peer', ", "(line 1, column 17)"),
    ],
)
def test_a_bad_config_file_is_a_user_error_naming_the_file(tmp_path, text, problem):
    path = tmp_path / "zenoh.json5"
    path.write_text(text)
    with pytest.raises(UserInputError) as caught:
        build_config(config_file=path)
    assert str(caught.value).startswith(f"bad Zenoh config file {str(path)!r}: ")
    assert problem in str(caught.value)
    assert "\n" not in str(caught.value) and ".rs:" not in str(caught.value)


def test_a_missing_config_file_is_a_user_error(tmp_path):
    with pytest.raises(UserInputError, match=r"Zenoh config file '.*nowhere.json5' does not exist"):
        build_config(config_file=tmp_path / "nowhere.json5")


def test_a_port_already_taken_is_a_user_error_naming_the_endpoint():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        endpoint = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        for config in (embedded_router_config([endpoint]), build_config(mode="peer", listen=[endpoint])):
            with pytest.raises(UserInputError) as caught:
                open_session(config)
            assert str(caught.value) == f"cannot listen on {endpoint}: the address is already in use" \
                " (another hrt mission or router?)"


def test_a_client_without_a_router_is_a_user_error_naming_the_endpoint():
    endpoint = free_tcp_endpoint()  # nobody listens there
    with pytest.raises(UserInputError, match=rf"^cannot reach a Zenoh router at {endpoint}: is it running\?$"):
        open_session(client_config([endpoint]))


def test_two_clients_with_scouting_off_meet_only_through_an_embedded_router():
    router_endpoint = free_tcp_endpoint()
    with open_session(embedded_router_config([router_endpoint])) as router:
        assert value(embedded_router_config([router_endpoint]), "scouting/multicast/enabled") is False
        with open_session(client_config([router_endpoint])) as first, \
                open_session(client_config([router_endpoint])) as second:
            assert [str(z) for z in first.info.routers_zid()] == [str(router.zid())]
            assert first.info.peers_zid() == []  # no direct link between the clients
            clock = LockstepClock()
            with ZenohBus(first, "m", codec(), "robot", clock) as robot, \
                    ZenohBus(second, "m", codec(), "world", clock) as world:
                seen = []
                world.subscribe("robot/*/pose", lambda key, payload: seen.append(payload))
                world.serve("world/where/*", lambda key, request: Pose(1.0, 2.0))
                eventually(lambda: seen, lambda: (robot.publish("robot/r1/pose", Pose(0.0, 0.0)),
                                                  world.pump(timeout_s=0.01)))
                assert seen[0] == Pose(0.0, 0.0)
                stop = threading.Event()
                server = threading.Thread(target=lambda: [world.pump(timeout_s=0.01) for _ in iter(stop.is_set, True)])
                server.start()
                try:
                    assert robot.request("world/where/r1", Where("r1"), timeout_s=WAIT_S) == Pose(1.0, 2.0)
                finally:
                    stop.set()
                    server.join(WAIT_S)
