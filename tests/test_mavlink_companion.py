"""The companion client against the real vehicle endpoint on loopback UDP, in lockstep simulated time.

The endpoint (vehicles.uav.mavlink_endpoint) runs the JSBSim F450 in this process; the companion reaches it
over a real UDP socket, exactly as a robot brain in another process would. ``pump`` advances the shared
lockstep clock and steps the endpoint, so no test depends on the wall clock; the sockets deliver
synchronously (tests/loopback_delivery.py), so none depends on when the kernel hands a datagram over
either. Expected geodesy is worked out here on a sphere (the endpoint uses the WGS-84 ellipsoid: the two
differ by well under 1 m over 100 m).
"""

from __future__ import annotations

import math

import pytest

from comms.mavlink_body import MavlinkBody
from comms.mavlink_companion import (
    CommandResult,
    CompanionError,
    LandedState,
    MavlinkCompanion,
    mavlink,
)
from hrt.body import Body, BodyMode
from hrt.clock import LockstepClock
from hrt.errors import UserInputError
from loopback_delivery import deliver_synchronously, wrap
from vehicles.uav.geo import GeoPoint
from vehicles.uav.jsbsim_vehicle import JSBSimF450
from vehicles.uav.mavlink_endpoint import MavlinkVehicleEndpoint

HOME = GeoPoint(47.397742, 8.545594, 488.0)
EARTH_RADIUS_M = 6_371_000.0
DT_S = 0.05


def north_of_home_deg(metres: float) -> float:
    return HOME.lat_deg + math.degrees(metres / EARTH_RADIUS_M)


def east_of_home_deg(metres: float) -> float:
    return HOME.lon_deg + math.degrees(metres / (EARTH_RADIUS_M * math.cos(math.radians(HOME.lat_deg))))


def metres_between(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    dn = math.radians(lat2 - lat1) * EARTH_RADIUS_M
    de = math.radians(lon2 - lon1) * EARTH_RADIUS_M * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


class Loopback:
    """One endpoint and one companion on loopback, sharing a lockstep clock."""

    def __init__(self, signing_key: bytes | None = None, companion_key: bytes | None = None) -> None:
        self.clock = LockstepClock()
        self.endpoint = MavlinkVehicleEndpoint(
            JSBSimF450(), self.clock, sysid=1, listen=("127.0.0.1", 0), gcs=None, home=HOME, signing_key=signing_key
        )
        host, port = self.endpoint.local_address
        self.companion = MavlinkCompanion(f"udpout:{host}:{port}", self.clock, signing_key=companion_key)
        deliver_synchronously(self.endpoint, self.companion)  # sent before a pump = read in it, under any load

    def pump(self) -> None:
        self.clock.advance(DT_S)
        self.endpoint.step(DT_S)

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / DT_S)):
            self.companion.poll()
            self.pump()

    def do(self, pending, timeout_s: float = 5.0) -> None:
        self.companion.wait(pending, timeout_s, pump=self.pump)

    def until(self, condition, timeout_s: float, what: str):
        return self.companion.wait_for(condition, timeout_s, pump=self.pump, what=what)

    def close(self) -> None:
        self.companion.close()
        self.endpoint.close()


@pytest.fixture
def link():
    loop = Loopback()
    yield loop
    loop.close()


def body_stepper(link: Loopback, body: MavlinkBody):
    """``step_until(condition, timeout_s)``: step the loopback until the body's state meets ``condition``, and
    return that state."""

    def step_until(condition, timeout_s: float):
        deadline = link.clock.now_s() + timeout_s
        while link.clock.now_s() < deadline:
            state = body.state()
            if condition(state):
                return state
            link.pump()
        raise AssertionError(f"body did not get there in {timeout_s} s: {body.state()} {body.last_error}")

    return step_until


def airborne(link: Loopback, rel_alt_m: float = 20.0) -> None:
    link.until(lambda t: t.heartbeat_s is not None and t.position is not None, 5.0, "telemetry")
    link.do(link.companion.arm())
    link.do(link.companion.takeoff(rel_alt_m))
    link.until(lambda t: t.rel_alt_m is not None and t.rel_alt_m > rel_alt_m - 0.3, 20.0, "takeoff")


def test_heartbeats_flow_both_ways_and_telemetry_arrives(link):
    telemetry = link.until(
        lambda t: t.heartbeat_s is not None and t.position is not None and t.home is not None
        and t.battery_remaining is not None,
        10.0,
        "first telemetry",
    )
    assert link.companion.vehicle_alive
    assert not telemetry.armed and telemetry.landed_state == LandedState.ON_GROUND
    assert telemetry.home.lat_deg == pytest.approx(HOME.lat_deg, abs=1e-7)
    assert telemetry.home.alt_m == pytest.approx(HOME.alt_m, abs=0.01)
    assert abs(telemetry.rel_alt_m) < 0.1 and telemetry.battery_remaining > 0.95
    # The vehicle hears the companion's 1 Hz heartbeat as its controlling link: never silent for more than 1 s.
    silences = []
    for _ in range(60):
        link.run(0.05)
        silences.append(link.endpoint.autopilot.failsafe.link_silence_s(link.clock.now_s()))
    assert None not in silences and max(silences) <= 1.0 + DT_S
    assert link.companion.vehicle_alive


def test_arm_take_off_to_20_m_and_hold_it(link):
    airborne(link, 20.0)
    alts = []
    link.companion.subscribe(lambda t: alts.append(t.rel_alt_m))
    link.run(10.0)
    assert alts and all(abs(a - 20.0) < 0.5 for a in alts)
    telemetry = link.companion.telemetry
    assert telemetry.armed and telemetry.landed_state == LandedState.IN_AIR


def test_goto_a_point_100_m_away_then_return_and_land(link):
    airborne(link, 20.0)
    target_lat, target_lon = north_of_home_deg(60.0), east_of_home_deg(80.0)  # 100 m from home
    start = link.clock.now_s()
    link.do(link.companion.goto(target_lat, target_lon, 20.0, 10.0))

    def arrived(t):
        p = t.position
        speed = math.hypot(t.vn_m_s, t.ve_m_s)
        return metres_between(p.lat_deg, p.lon_deg, target_lat, target_lon) < 1.5 and speed < 0.5

    telemetry = link.until(arrived, 40.0, "arrival")
    assert link.clock.now_s() - start >= 10.0  # 100 m at 10 m/s
    assert telemetry.rel_alt_m == pytest.approx(20.0, abs=1.0)

    link.do(link.companion.return_to_launch())
    telemetry = link.until(lambda t: not t.armed, 90.0, "landing at home")
    p = telemetry.position
    assert metres_between(p.lat_deg, p.lon_deg, HOME.lat_deg, HOME.lon_deg) < 1.5
    assert abs(telemetry.rel_alt_m) < 0.2
    link.until(lambda t: t.landed_state == LandedState.ON_GROUND, 3.0, "landed state")


def test_hold_stops_a_moving_drone_and_land_brings_it_down_there(link):
    airborne(link, 15.0)
    link.do(link.companion.goto(north_of_home_deg(300.0), HOME.lon_deg, 15.0, 8.0))
    link.until(lambda t: t.vn_m_s > 7.5, 20.0, "cruise")
    link.do(link.companion.hold())
    telemetry = link.until(lambda t: math.hypot(t.vn_m_s, t.ve_m_s) < 0.2, 15.0, "stopped")
    stopped_at = telemetry.position
    link.do(link.companion.land())
    telemetry = link.until(lambda t: not t.armed, 60.0, "touchdown")
    p = telemetry.position
    assert metres_between(p.lat_deg, p.lon_deg, stopped_at.lat_deg, stopped_at.lon_deg) < 2.0


def test_udpin_waits_for_the_vehicle_to_call_and_answers_on_the_same_socket():
    clock = LockstepClock()
    with MavlinkCompanion("udpin:127.0.0.1:0", clock) as companion:
        endpoint = MavlinkVehicleEndpoint(
            JSBSimF450(), clock, sysid=1, listen=("127.0.0.1", 0), gcs=companion.local_address, home=HOME
        )
        deliver_synchronously(endpoint, companion)
        try:

            def pump():
                clock.advance(DT_S)
                endpoint.step(DT_S)

            companion.wait_for(lambda t: t.heartbeat_s is not None, 3.0, pump=pump, what="vehicle heartbeat")
            snapshots = []
            unsubscribe = companion.subscribe(snapshots.append)
            companion.wait(companion.arm(), 3.0, pump=pump)
            assert companion.wait_for(lambda t: t.armed, 3.0, pump=pump).armed
            assert snapshots and snapshots[-1].armed
            unsubscribe()
            count = len(snapshots)
            for _ in range(20):
                companion.poll()
                pump()
            assert len(snapshots) == count
        finally:
            endpoint.close()


def test_refusals_come_back_as_results_with_the_vehicles_reason(link):
    link.until(lambda t: t.position is not None, 5.0, "telemetry")
    takeoff = link.companion.takeoff(10.0)  # not armed
    with pytest.raises(CompanionError) as raised:
        link.do(takeoff)
    assert raised.value.result in (CommandResult.TEMPORARILY_REJECTED, CommandResult.DENIED)
    assert raised.value.command == "takeoff"
    link.run(0.2)
    assert "armed" in takeoff.detail.lower()
    unsupported = link.companion.command_long("set servo", mavlink.MAV_CMD_DO_SET_SERVO, 1.0, 1500.0)
    with pytest.raises(CompanionError):
        link.do(unsupported)
    assert unsupported.result == CommandResult.UNSUPPORTED


def test_reset_battery_fills_the_pack_on_the_ground_and_is_refused_armed(link):
    link.endpoint.autopilot.vehicle.battery.set_remaining(0.4)  # a drained pack, as after a sortie
    link.until(lambda t: t.battery_remaining == pytest.approx(0.4, abs=0.01), 5.0, "the drained pack reported")
    link.do(link.companion.reset_battery(100.0))
    full = link.until(lambda t: t.battery_remaining is not None and t.battery_remaining > 0.9, 3.0, "the new pack")
    assert full.battery_remaining == pytest.approx(1.0, abs=0.005)
    link.do(link.companion.arm())
    refused = link.companion.reset_battery(50.0)
    with pytest.raises(CompanionError) as raised:
        link.do(refused)
    assert raised.value.result == CommandResult.TEMPORARILY_REJECTED and raised.value.command == "reset_battery"
    link.run(0.2)
    assert "disarm" in refused.detail
    link.run(1.5)
    assert link.companion.telemetry.battery_remaining == pytest.approx(1.0, abs=0.005)


def test_the_client_refuses_bad_arguments_without_sending():
    clock = LockstepClock()
    with MavlinkCompanion("udpout:127.0.0.1:9", clock) as companion:  # nothing listens on the discard port
        for pending in (
            companion.goto(95.0, 8.0, 20.0),
            companion.goto(47.0, 8.0, math.nan),
            companion.goto(47.0, 8.0, 20.0, speed_m_s=0.0),
            companion.takeoff(-1.0),
            companion.reset_battery(100.5),
            companion.reset_battery(-1.0),
            companion.reset_battery(math.nan),
            companion.reset_battery(100.0, battery_mask=0),
            companion.reset_battery(100.0, battery_mask=1 << 16),
            companion.reset_battery(100.0, battery_mask=1.0),
        ):
            assert pending.result == CommandResult.INVALID_ARGUMENT and pending.done
            with pytest.raises(CompanionError):
                pending.raise_for_result()
        assert companion.takeoff(10.0).result == CommandResult.NO_VEHICLE  # no home altitude heard yet
        assert not companion.set_position_target(47.0, 200.0, 10.0)
    for url in ("udp:127.0.0.1:14550", "udpout:127.0.0.1", "udpin:host:notaport", "tcp:1.2.3.4:5"):
        with pytest.raises(UserInputError):
            MavlinkCompanion(url, clock)
    with pytest.raises(UserInputError):
        MavlinkCompanion("udpout:127.0.0.1:9", clock, signing_key=b"short")


def test_an_unanswered_command_is_resent_then_times_out():
    clock = LockstepClock()
    with MavlinkCompanion("udpout:127.0.0.1:9", clock, ack_timeout_s=1.0, max_attempts=3) as companion:
        pending = companion.arm()
        assert pending.attempts == 1 and not pending.done
        with pytest.raises(CompanionError) as raised:
            companion.wait(pending, timeout_s=10.0, pump=lambda: clock.advance(0.1))
        assert raised.value.result == CommandResult.TIMEOUT
        assert pending.attempts == 3
        assert 3.0 <= clock.now_s() < 4.0  # three attempts, one second each
        assert not companion.vehicle_alive


def test_garbage_and_other_systems_frames_do_not_disturb_the_client():
    import random
    import socket

    from pymavlink.dialects.v20 import common as dialect

    clock = LockstepClock()
    rng = random.Random(7)
    with MavlinkCompanion("udpin:127.0.0.1:0", clock) as companion:
        deliver_synchronously(companion)
        sender = wrap(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
        try:
            for _ in range(200):
                sender.sendto(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))), companion.local_address)
            # a well-formed heartbeat, but from system 42: not our vehicle
            other = dialect.MAVLink(None, srcSystem=42, srcComponent=1)
            frame = other.heartbeat_encode(dialect.MAV_TYPE_QUADROTOR, dialect.MAV_AUTOPILOT_GENERIC, 0, 0, 0).pack(other)
            sender.sendto(frame, companion.local_address)
            for _ in range(5):
                companion.poll()
        finally:
            sender.close()
        assert companion.bad_frames > 0
        assert companion.telemetry.heartbeat_s is None and not companion.vehicle_alive


def test_a_newer_command_of_the_same_id_supersedes_the_pending_one():
    clock = LockstepClock()
    with MavlinkCompanion("udpout:127.0.0.1:9", clock) as companion:
        first = companion.arm()
        second = companion.disarm()  # same MAV_CMD_COMPONENT_ARM_DISARM
        assert first.result == CommandResult.CANCELLED and not second.done


def test_guided_setpoints_move_the_drone(link):
    airborne(link, 15.0)
    link.do(link.companion.goto(HOME.lat_deg, HOME.lon_deg, 15.0, 5.0))  # into guided mode
    target_lat = north_of_home_deg(25.0)

    def stream_and_pump():
        link.companion.set_position_target(target_lat, HOME.lon_deg, 15.0)
        link.pump()

    link.companion.wait_for(
        lambda t: metres_between(t.position.lat_deg, t.position.lon_deg, target_lat, HOME.lon_deg) < 1.5,
        30.0,
        pump=stream_and_pump,
        what="setpoint reached",
    )


def test_signed_link_with_the_right_key_flies():
    key = bytes(range(32))
    loop = Loopback(signing_key=key, companion_key=key)
    try:
        loop.until(lambda t: t.position is not None, 5.0, "telemetry")
        loop.do(loop.companion.arm())
        assert loop.until(lambda t: t.armed, 3.0, "armed").armed
    finally:
        loop.close()


def test_the_body_adapter_flies_a_goto_from_the_ground_and_latches_stop(link):
    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=15.0)
    assert isinstance(body, Body)

    step_until = body_stepper(link, body)

    idle = step_until(lambda s: s.mode == BodyMode.IDLE, 5.0)
    assert math.hypot(idle.position_m[0], idle.position_m[1]) < 0.5 and idle.energy_fraction > 0.95

    body.goto(30.0, 40.0, 8.0)  # x east, y north, 50 m from home, at the cruise altitude
    assert body.state().mode == BodyMode.MOVING
    arrived = step_until(
        lambda s: s.mode == BodyMode.HOLDING and math.hypot(s.position_m[0] - 30.0, s.position_m[1] - 40.0) < 1.5,
        60.0,
    )
    assert arrived.position_m[2] == pytest.approx(15.0, abs=1.0)
    # the cheap accessors agree with the state
    assert tuple(body.xy) == pytest.approx(arrived.position_m[:2])
    assert body.energy_fraction == arrived.energy_fraction and body.mode == BodyMode.HOLDING
    body.busy(5.0)
    assert body.is_busy()
    link.run(5.5)
    assert not body.is_busy() and body.state().mode == BodyMode.HOLDING

    body.goto(-20.0, 0.0, 8.0)
    step_until(lambda s: s.mode == BodyMode.MOVING and math.hypot(*s.velocity_m_s[:2]) > 3.0, 20.0)
    body.stop()
    link.run(8.0)  # brake and settle
    stopped = body.state()
    assert stopped.mode == BodyMode.STOPPED and math.hypot(*stopped.velocity_m_s[:2]) < 0.2
    body.goto(0.0, 0.0, 8.0)  # ignored while latched
    assert "stopped" in body.last_error
    link.run(3.0)
    still = body.state()
    assert still.mode == BodyMode.STOPPED
    assert math.dist(still.position_m, stopped.position_m) < 0.5
    body.release()
    body.goto(0.0, 0.0, 8.0)
    step_until(lambda s: s.mode == BodyMode.HOLDING and math.hypot(*s.position_m[:2]) < 1.5, 60.0)


def test_the_body_reports_a_refused_step_and_a_lost_link_as_fault(link):
    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=15.0)
    for _ in range(40):
        body.update()
        link.pump()
    assert body.state().mode == BodyMode.IDLE
    body.goto(0.0, 800.0, 8.0)  # 800 m north: outside the endpoint's 500 m fence
    deadline = link.clock.now_s() + 40.0
    while body.state().mode != BodyMode.FAULT and link.clock.now_s() < deadline:
        link.pump()
    assert body.state().mode == BodyMode.FAULT
    assert "goto" in body.last_error and "fence" in body.last_error.lower()
    repositions = link.endpoint.counters.commands.get(mavlink.MAV_CMD_DO_REPOSITION, 0)
    for _ in range(20):  # the brain insists on the same goal: not resent, still FAULT
        body.goto(0.0, 800.0, 8.0)
        link.pump()
    assert link.endpoint.counters.commands.get(mavlink.MAV_CMD_DO_REPOSITION, 0) == repositions
    assert body.state().mode == BodyMode.FAULT
    # the vehicle goes silent: no heartbeat for longer than the link timeout
    body.hold()
    link.endpoint.close()
    for _ in range(round(4.0 / DT_S)):
        link.clock.advance(DT_S)
        body.update()
    assert not link.companion.vehicle_alive and body.state().mode == BodyMode.FAULT


class ReasonHeldBack:
    """The companion's socket, holding back the STATUSTEXTs that follow the COMMAND_ACK of ``command`` until
    :meth:`release`: on a real network the vehicle's reason can come a poll after its ACK."""

    def __init__(self, sock, command: int) -> None:
        self.sock = sock
        self.command = command
        self.held: list = []
        self.holding = False  # from the ACK on
        self.released = False

    def recvfrom(self, bufsize: int, flags: int = 0):
        while True:
            if self.released and self.held:
                return self.held.pop(0)
            data, address = self.sock.recvfrom(bufsize, flags)
            msg_id = int.from_bytes(data[7:10], "little") if data[:1] == b"\xfd" else None
            if msg_id == mavlink.MAVLINK_MSG_ID_COMMAND_ACK and int.from_bytes(data[10:12], "little") == self.command:
                self.holding = not self.released
            elif msg_id == mavlink.MAVLINK_MSG_ID_STATUSTEXT and self.holding:
                self.held.append((data, address))
                continue
            return data, address

    def release(self) -> None:
        self.released, self.holding = True, False

    def __getattr__(self, name):
        return getattr(self.sock, name)


def test_a_refusals_reason_that_comes_after_the_fault_still_reaches_last_error(link):
    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=15.0)
    for _ in range(40):
        body.update()
        link.pump()
    late = ReasonHeldBack(link.companion.conn.port, mavlink.MAV_CMD_DO_REPOSITION)
    link.companion.conn.port = late
    body.goto(0.0, 800.0, 8.0)  # outside the 500 m fence
    deadline = link.clock.now_s() + 40.0
    while body.state().mode != BodyMode.FAULT and link.clock.now_s() < deadline:
        link.pump()
    assert body.state().mode == BodyMode.FAULT
    assert late.held and body.last_error == "goto: denied"  # the ACK is in, its reason not yet
    late.release()
    body.update()
    assert body.last_error.startswith("goto: denied (") and "fence" in body.last_error.lower()


def test_a_brain_that_repeats_its_goto_every_tick_still_gets_there(link):
    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=12.0)
    for _ in range(40):
        body.update()
        link.pump()
    sent_before = link.endpoint.counters.commands.copy()
    deadline = link.clock.now_s() + 60.0
    while link.clock.now_s() < deadline:
        body.goto(-25.0, 10.0, 6.0)  # every tick, as a behaviour tree re-issues its goal
        state = body.state()
        if state.mode == BodyMode.HOLDING and math.hypot(state.position_m[0] + 25.0, state.position_m[1] - 10.0) < 1.5:
            break
        link.pump()
    else:
        raise AssertionError(f"never arrived: {body.state()} {body.last_error}")
    assert body.last_error == ""
    sent = {cmd: n - sent_before.get(cmd, 0) for cmd, n in link.endpoint.counters.commands.items()}
    assert sent.get(mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == 1
    assert sent.get(mavlink.MAV_CMD_NAV_TAKEOFF) == 1
    assert sent.get(mavlink.MAV_CMD_DO_REPOSITION) == 1


BATTERY_RESET = 42651  # MAV_CMD_BATTERY_RESET (ArduPilot's dialect)


def ready_body(link, cruise_alt_m: float = 10.0) -> MavlinkBody:
    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=cruise_alt_m)
    for _ in range(40):
        body.update()
        link.pump()
    assert body.state().mode == BodyMode.IDLE
    return body


def test_the_body_charges_by_landing_waiting_from_touchdown_then_resetting_the_battery(link):
    body = ready_body(link)
    body.goto(15.0, 10.0, 6.0)
    deadline = link.clock.now_s() + 60.0
    while not (body.state().mode == BodyMode.HOLDING and link.companion.telemetry.rel_alt_m > 9.0):
        assert link.clock.now_s() < deadline, body.state()
        link.pump()
    body.charge(6.0)
    touchdown_s = reset_s = None
    while body.state().mode == BodyMode.CHARGING:
        assert body.is_busy()
        vehicle = link.endpoint.autopilot.state
        if touchdown_s is None and vehicle.landed and not vehicle.armed:
            touchdown_s = link.clock.now_s()
        if reset_s is None and link.endpoint.counters.commands.get(BATTERY_RESET, 0):
            reset_s = link.clock.now_s()
        assert link.clock.now_s() < deadline + 60.0, body.state()
        link.pump()
    assert not body.is_busy() and body.last_error == ""
    assert body.state().mode == BodyMode.IDLE and body.energy_fraction == pytest.approx(1.0, abs=0.005)
    assert touchdown_s is not None and reset_s is not None
    # the body hears of the touchdown within a heartbeat or two (1 Hz), and counts the duration from there
    assert touchdown_s + 6.0 <= reset_s <= touchdown_s + 6.0 + 2.5
    assert link.endpoint.counters.commands[BATTERY_RESET] == 1
    # the next goto arms and takes off again
    takeoffs = link.endpoint.counters.commands.get(mavlink.MAV_CMD_NAV_TAKEOFF, 0)
    body.goto(0.0, 0.0, 6.0)
    while not (body.state().mode == BodyMode.HOLDING and math.hypot(*body.xy) < 1.5):
        assert link.clock.now_s() < deadline + 120.0, body.state()
        link.pump()
    assert link.endpoint.counters.commands[mavlink.MAV_CMD_NAV_TAKEOFF] == takeoffs + 1


def test_a_refused_battery_reset_makes_the_body_fault_and_a_new_goto_clears_it(link):
    body = ready_body(link)
    body.charge(3.0)  # on the ground, disarmed: the charging time starts now
    assert body.state().mode == BodyMode.CHARGING
    link.do(link.companion.arm())  # someone arms it meanwhile: the vehicle will refuse the pack swap
    deadline = link.clock.now_s() + 10.0
    while body.state().mode == BodyMode.CHARGING:
        assert link.clock.now_s() < deadline, body.state()
        link.pump()
    link.run(0.2)  # the reason follows the ACK
    assert body.state().mode == BodyMode.FAULT and not body.is_busy()
    assert body.last_error.startswith("reset_battery: temporarily_rejected") and "disarm" in body.last_error
    body.goto(5.0, 0.0, 4.0)
    assert body.state().mode == BodyMode.MOVING and body.last_error == ""


def test_a_charge_with_a_bad_duration_or_while_stopped_is_ignored_and_said_so(link):
    body = ready_body(link)
    for bad in (-1.0, math.nan, math.inf):
        body.charge(bad)
        assert body.state().mode == BodyMode.IDLE and "duration" in body.last_error
    body.stop()
    body.charge(1.0)
    assert "stopped" in body.last_error
    link.run(3.0)
    assert body.state().mode == BodyMode.STOPPED and link.endpoint.counters.commands.get(BATTERY_RESET, 0) == 0


@pytest.mark.parametrize("how", ["ground station", "failsafe"])
def test_a_drone_another_station_or_its_failsafe_takes_is_left_to_them_until_released(link, how):
    import socket

    from pymavlink.dialects.v20 import common as dialect

    body = MavlinkBody(link.companion, "uav1", cruise_alt_m=15.0)

    step_until = body_stepper(link, body)

    step_until(lambda s: s.mode == BodyMode.IDLE, 5.0)
    body.goto(60.0, 80.0, 8.0)  # 100 m out
    step_until(lambda s: s.mode == BodyMode.MOVING and math.hypot(*s.position_m[:2]) > 20.0, 60.0)
    station = wrap(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
    gcs = dialect.MAVLink(None, srcSystem=255, srcComponent=190)  # an operator's ground station
    try:
        if how == "ground station":  # it sends a return to launch
            frame = gcs.command_long_encode(1, 1, dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
        else:  # it shrinks the fence under the drone: the vehicle's failsafe returns it home
            frame = gcs.param_set_encode(1, 1, b"FENCE_RADIUS_M", 10.0, dialect.MAV_PARAM_TYPE_REAL32)
        station.sendto(frame.pack(gcs), link.endpoint.local_address)
        taken = step_until(lambda s: s.mode == BodyMode.STOPPED, 5.0)
    finally:
        station.close()
    notes = body.take_notes()
    assert len(notes) == 1 and "its drone was taken over" in notes[0]
    assert ("a return to launch accepted from system 255" in body.taken_over if how == "ground station"
            else body.taken_over.startswith("the vehicle's failsafe: "))
    # the body sends nothing of its own: the vehicle goes home as it was told, whatever the brain asks
    body.goto(60.0, 80.0, 8.0)
    body.hold()
    home = step_until(lambda s: math.hypot(*s.position_m[:2]) < 2.0, 90.0)
    assert home.mode == BodyMode.STOPPED and body.take_notes() == []
    assert math.hypot(*home.position_m[:2]) < math.hypot(*taken.position_m[:2])
    if how == "failsafe":
        link.endpoint.autopilot.params.set("FENCE_RADIUS_M", 500.0, dialect.MAV_PARAM_TYPE_REAL32)
    # handed back: it flies again
    body.release()
    assert body.taken_over == ""
    body.goto(20.0, 20.0, 8.0)
    step_until(lambda s: s.mode == BodyMode.HOLDING and math.hypot(s.position_m[0] - 20.0, s.position_m[1] - 20.0) < 1.5,
               90.0)
