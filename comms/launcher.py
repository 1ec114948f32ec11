"""The live mission as processes: an embedded Zenoh router, the world service, the drones, the robot nodes.

:class:`MissionLauncher` is what ``hrt mission`` drives. It opens a Zenoh router in this process on the
``--listen`` endpoint (zenoh-python's ``mode: "router"``: nothing else to install), starts ``hrt world``, one
``hrt uav`` per drone (each reachable by a ground station on its own UDP port), and one ``hrt robot`` per robot
of the scenario's team, each its own process connected to the router as a Zenoh client; it watches the
mission on the bus (states, score, log, the end) and, when the mission is over or interrupted, ends every
process: the world first (it publishes the end; every robot holds and leaves), then whatever is left (SIGTERM,
then SIGKILL after a grace period). A process that fails at start fails the launch with its own error line,
and nothing is left running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from hrt.clock import WallClock
from hrt.errors import UserInputError

GRACE_S = 5.0


@dataclass
class Child:
    name: str
    argv: list[str]
    process: subprocess.Popen
    stderr_path: Path

    def first_error_line(self) -> str:
        try:
            lines = [ln for ln in self.stderr_path.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            return ""
        errors = [ln for ln in lines if "error" in ln.lower()]
        return (errors or lines or [""])[-1]


@dataclass
class DroneSpec:
    robot_id: str
    sysid: int
    companion_port: int  # where the robot node listens for its drone (the drone's --gcs)
    vehicle_port: int  # where the drone listens: a ground station points here
    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass
class MissionLauncher:
    mission: str
    scenario: str
    seed: int
    speed: float
    duration_s: float
    listen: str
    out: Path
    drones: list[DroneSpec] = field(default_factory=list)
    robot_ids: list[str] = field(default_factory=list)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    uav_model: str = "jsbsim"
    lockstep: bool = False
    external_router: bool = False  # ``listen`` is an ordinary router's endpoint: connect to it, start none
    credentials: object = None  # comms.zenoh_auth.MissionCredentials: secure the router (only operators command)
    operator: str = "operator"
    robots_per_process: int = 1  # > 1: kinematic robots share processes in groups of this many (robot_groups)
    children: list[Child] = field(default_factory=list)
    router: object = None  # the in-process router session (an open mission)
    session: object = None  # the launcher's own session: the router's, or an operator's client of the router
    _router_log_read: int = 0

    def _hrt(self, *args: str) -> list[str]:
        return [sys.executable, "-m", "hrt.cli", *args]

    def _live(self) -> list[str]:
        secured = ["--credentials", str(self.credentials.path)] if self.credentials is not None else []
        return ["--mission", self.mission, "--mode", "client", "--connect", self.listen,
                "--scenario", self.scenario, "--seed", str(self.seed)] + (["--lockstep"] if self.lockstep else []) + secured

    def _spawn(self, name: str, argv: list[str]) -> Child:
        stderr_path = self.out / "logs" / f"{name}.err"
        stderr_path.parent.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ, JSBSIM_DEBUG="0", PYTHONUNBUFFERED="1", HRT_LAUNCHER_PID=str(os.getpid()))
        with open(stderr_path, "wb") as err:
            process = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=err, stderr=err, env=env,
                                       start_new_session=True)  # Ctrl-C at the terminal reaches only us
        child = Child(name, argv, process, stderr_path)
        self.children.append(child)
        return child

    def start(self) -> None:
        from comms.zenoh_config import embedded_router_config, open_session

        self.out.mkdir(parents=True, exist_ok=True)
        try:
            if self.external_router:
                from comms.zenoh_config import client_config

                self.session = open_session(client_config([self.listen]))
            elif self.credentials is None:
                self.router = self.session = open_session(embedded_router_config([self.listen]))
            else:
                from comms.zenoh_auth import bind_robot_logins

                # each robot process logs in as itself, allowed to put only its own robots' keys
                self.credentials = bind_robot_logins(self.credentials.path, self.robot_groups())
                self._start_secured_router()
            world = self._spawn("world", self._hrt("world", *self._live(), "--speed", repr(self.speed),
                                                   "--duration", repr(self.duration_s), "--log",
                                                   str(self.out / "mission.log"), "--start-timeout", "120"))
            # the robots start once the world answers: started together, dozens of processes importing at once
            # on a small machine can keep the world from answering within a robot's patience
            self._wait_for_world(world)
            for d in self.drones:
                self._spawn(f"uav-{d.robot_id}", self._hrt(
                    "uav", "--sysid", str(d.sysid), "--gcs", f"udp:127.0.0.1:{d.companion_port}",
                    "--listen", f"udp:127.0.0.1:{d.vehicle_port}", "--lat", repr(d.lat_deg), "--lon", repr(d.lon_deg),
                    "--alt", repr(d.alt_m), "--speed", repr(self.speed), "--model", self.uav_model))
            drone_of = {d.robot_id: d for d in self.drones}
            origin = ",".join(repr(v) for v in self.origin)
            for group in self.robot_groups():
                argv = self._hrt("robot", "--id", ",".join(group), *self._live())
                login = self.credentials.robot_login(group) if self._secured_here() else None
                if login is not None:
                    argv += ["--user", login]
                if group[0] in drone_of:
                    d = drone_of[group[0]]
                    argv += ["--body", f"mavlink:udp:127.0.0.1:{d.companion_port}", "--sysid", str(d.sysid),
                             "--origin", origin]
                self._spawn(group[0] if len(group) == 1 else f"{group[0]}-{group[-1]}", argv)
        except BaseException:
            self.stop()
            raise

    def _secured_here(self) -> bool:
        """This launcher runs the mission's secured router (its robot processes have logins of their own)."""
        return self.credentials is not None and not self.external_router

    def robot_groups(self) -> list[list[str]]:
        """The robots of each robot process: one each, unless ``robots_per_process`` > 1 -- then the robots on
        kinematic bodies go in groups of that many (``hrt robot --id a,b,c``), in roster order; a drone's robot
        node (MAVLink) always has a process of its own, and so has every robot in lockstep."""
        per = max(1, int(self.robots_per_process))
        if per == 1 or self.lockstep:
            return [[r] for r in self.robot_ids]
        flying = {d.robot_id for d in self.drones}
        groups = [[r] for r in self.robot_ids if r in flying]
        rest = [r for r in self.robot_ids if r not in flying]
        return groups + [rest[k:k + per] for k in range(0, len(rest), per)]

    def _wait_for_world(self, world: Child, timeout_s: float = 120.0) -> None:
        from comms.live_node import codec
        from hrt.messages import ConstantsRequest

        request = codec().encode(ConstantsRequest("launcher"), "launcher", 0.0, 0)
        key = f"hrt/{self.mission}/world/constants"
        real = WallClock(1.0)
        deadline = real.now_s() + timeout_s
        while real.now_s() < deadline:
            if world.process.poll() is not None:
                return  # it failed: the caller sees it among the failed children
            if any(reply.ok is not None for reply in self.session.get(key, payload=request, timeout=1.0)):
                return
            real.sleep_until(real.now_s() + 0.2)

    def _start_secured_router(self) -> None:
        """The router in a process of its own, checking users and access rules, its refusals logged to a file."""
        from comms.zenoh_auth import ACL_LOG_FILTER, apply_settings, client_auth_settings
        from comms.zenoh_config import client_config, open_session

        log_path = self.out / "logs" / "router.log"
        log_path.parent.mkdir(parents=True, exist_ok=True)
        # NO_COLOR: plain log lines (fewer bytes for the router to write and to read back)
        env = dict(os.environ, RUST_LOG=ACL_LOG_FILTER, NO_COLOR="1", PYTHONUNBUFFERED="1",
                   HRT_LAUNCHER_PID=str(os.getpid()))
        with open(log_path, "wb") as out:
            process = subprocess.Popen([sys.executable, "-m", "comms.router", "--listen", self.listen,
                                        "--credentials", str(self.credentials.path)],
                                       stdin=subprocess.DEVNULL, stdout=out, stderr=out, env=env, start_new_session=True)
        self.router_child = Child("router", process.args, process, log_path)
        real = WallClock(1.0)
        deadline = real.now_s() + 20.0
        while "ready" not in log_path.read_text(errors="replace"):
            if process.poll() is not None or real.now_s() > deadline:
                line = self.router_child.first_error_line()
                process.kill()
                raise UserInputError(f"the mission's router did not start: {line}")
            real.sleep_until(real.now_s() + 0.05)
        config = apply_settings(client_config([self.listen]), client_auth_settings(self.credentials, self.operator))
        self.session = open_session(config)

    def refusals(self) -> dict[tuple[str, str], int]:
        """Commands the router refused since the last call, as (user, key) -> count (from its log)."""
        from comms.zenoh_auth import count_denials

        child = getattr(self, "router_child", None)
        if child is None:
            return {}
        with open(child.stderr_path, "rb") as log:
            log.seek(self._router_log_read)
            data = log.read()
        end = data.rfind(b"\n") + 1  # whole lines only
        self._router_log_read += end
        counts: dict[tuple[str, str], int] = {}
        for (user, message, key), n in count_denials(data[:end].decode(errors="replace").splitlines()).items():
            if key.endswith("/cmd") and message == "put":
                counts[(user, key)] = counts.get((user, key), 0) + n
        return counts

    def failed_children(self) -> list[Child]:
        """Children that have exited with an error (a failed start, a crash, a kill)."""
        return [c for c in self.children if c.process.poll() not in (None, 0)]

    def world_done(self) -> bool:
        world = self.children[0] if self.children else None
        return world is not None and world.process.poll() is not None

    def stop(self, world_first: bool = True, keep_router: bool = False) -> None:
        """End every process: the world first (it ends the mission, so robots hold and leave), then the rest;
        then the router and the launcher's session, unless ``keep_router`` (to hear the last messages)."""
        if world_first and self.children and self.children[0].process.poll() is None:
            self.children[0].process.send_signal(signal.SIGTERM)
            _wait([self.children[0]], GRACE_S)
        robots = [c for c in self.children if c.process.poll() is None]
        _wait(robots, 2.0)  # robots leave on the world's end message
        for child in self.children:
            if child.process.poll() is None:
                child.process.send_signal(signal.SIGTERM)
        _wait(self.children, GRACE_S)
        for child in self.children:
            if child.process.poll() is None:
                child.process.kill()
                child.process.wait()
        if keep_router:
            return
        if self.session is not None:
            self.session.close()
            self.session = self.router = None
        child = getattr(self, "router_child", None)
        if child is not None and child.process.poll() is None:
            child.process.send_signal(signal.SIGTERM)
            _wait([child], GRACE_S)
            if child.process.poll() is None:
                child.process.kill()
                child.process.wait()


def _wait(children: list[Child], timeout_s: float) -> None:
    real = WallClock(1.0)  # supervising child processes: real time, not mission time
    deadline = real.now_s() + timeout_s
    for child in children:
        remaining = deadline - real.now_s()
        if remaining <= 0:
            return
        try:
            child.process.wait(timeout=remaining)
        except subprocess.TimeoutExpired:
            return


def check_port_free(endpoint: str) -> None:
    """A tcp endpoint on this machine must be free before the router takes it (one clear line if not)."""
    import socket

    proto, _, address = endpoint.partition("/")
    host, _, port = address.rpartition(":")
    if proto != "tcp" or not port.isdigit():
        return
    with socket.socket(socket.AF_INET6 if host.startswith("[") else socket.AF_INET, socket.SOCK_STREAM) as s:
        if os.name == "posix":
            # as Zenoh's listener binds: a port whose last connections linger in TIME_WAIT (a mission that just
            # ended) is free to listen on; one that another socket listens on is still refused
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host.strip("[]"), int(port)))
        except OSError as exc:
            raise UserInputError(f"--listen {endpoint}: the port is already taken ({exc.strerror or exc})") from None


def check_udp_ports_free(ports: dict[int, str], hint: str = "") -> None:
    """Every UDP port on 127.0.0.1 in ``ports`` (port -> whose) must be free (one clear line naming the first taken)."""
    import socket

    for port, whose in sorted(ports.items()):
        if not 0 < port < 65536:
            raise UserInputError(f"{whose}: udp port {port} is out of range 1-65535{hint}")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError as exc:
                raise UserInputError(f"{whose}: udp port {port} is already taken ({exc.strerror or exc}){hint}") from None
