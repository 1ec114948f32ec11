"""``hrt uav``: one simulated drone on MAVLink 2, as PX4's SITL offers one.

By default it sends to a ground station at udp:127.0.0.1:14550 (where QGroundControl and MAVProxy listen) and
listens on udp:127.0.0.1:(18570 + sysid - 1) for whoever talks to it (it also answers every peer that sends it
a valid frame). ``--speed K`` runs it K times faster than real time; ``--duration`` ends it after that much
mission time. ``--flavour`` chooses how the vehicle names its modes (px4, the default, ardupilot or generic:
``vehicles.uav.flavour``). Bad flags, an unreadable or short key file, or a busy port: one line on stderr, exit
code 2.
"""

from __future__ import annotations

import argparse
import math
import sys

from hrt.errors import UserInputError

HELP = "run one simulated UAV (JSBSim F450 or point mass) behind a MAVLink 2 vehicle endpoint"

DEFAULT_LAT_DEG, DEFAULT_LON_DEG, DEFAULT_ALT_M = 47.397742, 8.545594, 488.0  # PX4 SITL's home


def udp_address(text: str) -> tuple[str, int]:
    """'udp:HOST:PORT' (or 'HOST:PORT') -> (host, port)."""
    scheme = text.split(":", 1)[0].lower()
    if scheme in ("tcp", "tcpin", "tcpout", "serial", "udpin", "udpout", "udpbcast") and text.count(":") >= 1:
        raise argparse.ArgumentTypeError(f"{text!r}: the vehicle speaks MAVLink over UDP only (udp:HOST:PORT)")
    body = text[4:] if text.startswith("udp:") else text
    host, sep, port_text = body.rpartition(":")
    if not sep or not host or not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not udp:HOST:PORT")
    return host, int(port_text)


def _bounded(kind, low: float, high: float, name: str):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{name} must be within [{low:g}, {high:g}], got {text}")
        return value

    return parse


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        return name.strip().upper(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param wants NAME=NUMBER, got {text!r}") from None


def _flavour(text: str) -> str:
    from vehicles.uav.flavour import flavour_named

    try:
        return flavour_named(text).name
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _resolve(address: tuple[str, int], flag: str) -> tuple[str, int]:
    import socket

    host, port = address
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except OSError as exc:
        raise UserInputError(f"{flag}: cannot resolve host {host!r}: {exc.strerror or exc}") from None
    return infos[0][4][0], port


def _check_sendable(address: tuple[str, int], flag: str) -> None:
    """Refuse a destination every telemetry frame would fail to reach (the endpoint drops such frames quietly).

    Port 0 cannot be sent to, and a broadcast address needs SO_BROADCAST, which the endpoint does not set. A UDP
    ``connect`` sends nothing, but the kernel checks the route there, so it also finds a local subnet's broadcast.
    """
    import socket

    host, port = address
    if port == 0:
        raise UserInputError(f"{flag}: port 0 cannot be sent to (got udp:{host}:0); give the ground station's port")
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(address)
    except OSError as exc:
        raise UserInputError(f"{flag}: cannot send to udp:{host}:{port} ({exc.strerror or exc}; "
                             f"a broadcast address is not supported)") from None
    finally:
        probe.close()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sysid", type=_bounded(int, 1, 255, "--sysid"), default=1, help="MAVLink system id (1-255)")
    parser.add_argument("--gcs", type=udp_address, default=("127.0.0.1", 14550), metavar="udp:HOST:PORT",
                        help="ground station to send to (default udp:127.0.0.1:14550)")
    parser.add_argument("--listen", type=udp_address, default=None, metavar="udp:HOST:PORT",
                        help="address to listen on (default udp:127.0.0.1:18570+sysid-1)")
    parser.add_argument("--lat", type=_bounded(float, -89.9, 89.9, "--lat"), default=DEFAULT_LAT_DEG, help="home latitude, degrees")
    parser.add_argument("--lon", type=_bounded(float, -180, 180, "--lon"), default=DEFAULT_LON_DEG, help="home longitude, degrees")
    parser.add_argument("--alt", type=_bounded(float, -500, 9000, "--alt"), default=DEFAULT_ALT_M, help="home altitude AMSL, metres")
    parser.add_argument("--speed", type=_bounded(float, 0.01, 1000, "--speed"), default=1.0, help="times faster than real time")
    parser.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key: 32 raw bytes or 64 hex digits")
    parser.add_argument("--model", choices=("jsbsim", "point-mass"), default="jsbsim", help="flight model")
    parser.add_argument("--flavour", type=_flavour, default="px4", metavar="px4|ardupilot|generic",
                        help="which autopilot's mode names and numbers the vehicle speaks (default px4)")
    parser.add_argument("--duration", type=_bounded(float, 0, 1e9, "--duration"), default=None,
                        help="stop after this many seconds of mission time (default: run until Ctrl-C)")
    parser.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                        help="set a vehicle parameter at start (repeatable), e.g. FS_LINK_HOLD_S=3")


GCS_HEARTBEAT_S = 1.0  # a ground station's heartbeat period, in real seconds (QGroundControl, MAVProxy, MAVSDK)


def link_loss_note(speed: float, params) -> str:
    """A warning when, at ``speed``, a ground station's 1 Hz heartbeat (paced by the wall clock) arrives less often
    in mission time than the link-loss failsafe waits (FS_LINK_HOLD_S is mission time): the vehicle would hold
    again and again. "" when it would not."""
    if not params["FS_LINK_ENABLE"]:
        return ""
    gap_s = GCS_HEARTBEAT_S * speed  # mission seconds between two heartbeats of a real ground station
    hold_s = params["FS_LINK_HOLD_S"]
    if gap_s < hold_s:
        return ""
    longer_s = max(10, math.ceil(3 * gap_s))  # room for a heartbeat or two lost
    cure = (f"--param FS_LINK_HOLD_S={longer_s} or --param FS_LINK_ENABLE=0" if longer_s <= params.spec("FS_LINK_HOLD_S").max
            else "--param FS_LINK_ENABLE=0")
    return (f"hrt uav: note: at --speed {speed:g} a ground station's 1 Hz heartbeat comes every {gap_s:g} s of mission "
            f"time, no sooner than FS_LINK_HOLD_S = {hold_s:g} s: the link-loss failsafe will hold the vehicle. Give "
            f"{cure}, or send heartbeats at the vehicle's pace")


def run(args: argparse.Namespace) -> int:
    import logging

    from hrt.clock import WallClock
    from vehicles.uav.geo import GeoPoint
    from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint, default_listen_port, run_endpoints
    from vehicles.uav.params import ParamError
    from vehicles.uav.signing import load_signing_key

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    key = load_signing_key(args.signing_key) if args.signing_key else None
    if args.model == "jsbsim":
        from vehicles.uav.jsbsim_vehicle import JSBSimF450

        vehicle = JSBSimF450(home_lat_deg=args.lat, home_lon_deg=args.lon)
    else:
        from vehicles.uav.point_mass import PointMassVehicle

        vehicle = PointMassVehicle()
    listen = args.listen or ("127.0.0.1", default_listen_port(args.sysid))
    gcs = _resolve(args.gcs, "--gcs")  # once, here: a typo must not turn into silently dropped telemetry
    _check_sendable(gcs, "--gcs")
    clock = WallClock(args.speed)
    try:
        endpoint = MavlinkVehicleEndpoint(vehicle, clock, sysid=args.sysid, listen=listen, gcs=gcs,
                                          home=GeoPoint(args.lat, args.lon, args.alt), params=dict(args.param),
                                          signing_key=key, flavour=args.flavour)
    except ParamError as exc:
        raise UserInputError(f"--param: {exc}") from None
    except OSError as exc:
        raise UserInputError(str(exc)) from None
    host, port = endpoint.local_address
    print(f"hrt uav: sysid {args.sysid} ({args.model}, {args.flavour} flavour) listening on udp:{host}:{port}, sending to "
          f"udp:{args.gcs[0]}:{args.gcs[1]}, signing {'on' if key else 'OFF'}, speed {args.speed:g}x", flush=True)
    import os

    parent = os.environ.get("HRT_LAUNCHER_PID", "")  # started by hrt mission: end with it, leave no orphan
    note = "" if parent else link_loss_note(args.speed, endpoint.params)  # a mission's companion keeps its pace
    if note:
        print(note, file=sys.stderr, flush=True)
    try:
        # One loop every 20 ms of wall time (fewer sleeps at high speed); the vehicle steps in pieces <= 0.1 s.
        orphaned = (lambda: os.getppid() != int(parent)) if parent.isdigit() else None
        run_endpoints([endpoint], clock, dt_s=min(1.0, 0.02 * args.speed), until_s=args.duration, max_step_s=0.1,
                      should_stop=orphaned)
    finally:
        endpoint.close()
    return 0
