"""Presence through liveliness tokens: history, withdrawal, a killed process seen gone, delivery by pump."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from comms.presence import Presence
from comms.zenoh_bus import ZenohBus
from comms.zenoh_config import build_config, open_session
from hrt.clock import LockstepClock
from zenoh_harness import WAIT_S, codec, eventually, free_tcp_endpoint, peer_pair

ROOT = Path(__file__).resolve().parents[1]


def test_a_watch_sees_present_tokens_first_then_a_withdrawal():
    with peer_pair() as (first, second):
        with Presence(first, "m") as robots, Presence(second, "m") as console:
            robots.announce("c1")
            robots.announce("c2")
            events = []
            console.watch(lambda node, alive: events.append((node, alive)))
            eventually(lambda: len(events) == 2, lambda: console.pump(timeout_s=0.01))
            assert sorted(events) == [("c1", True), ("c2", True)]
            assert console.alive == {"c1", "c2"}
            robots.withdraw("c1")
            eventually(lambda: len(events) == 3, lambda: console.pump(timeout_s=0.01))
            assert events[-1] == ("c1", False)
            assert console.alive == {"c2"}


def test_presence_events_go_through_the_bus_pump_in_the_callers_thread():
    with peer_pair() as (first, second):
        with ZenohBus(second, "m", codec(), "console", LockstepClock()) as bus, \
                Presence(second, "m", bus) as console, Presence(first, "m") as robots:
            threads = []
            console.watch(lambda node, alive: threads.append((node, threading.get_ident())))
            robots.announce("o1")
            eventually(lambda: bus.pending() > 0)
            assert threads == [] and console.pump() == 0  # queued on the bus, not on the presence
            eventually(lambda: threads, lambda: bus.pump(timeout_s=0.01))
            assert threads == [("o1", threading.get_ident())]


def test_a_watch_can_follow_one_node_and_close():
    with peer_pair() as (first, second):
        with Presence(first, "m") as robots, Presence(second, "m") as console:
            events = []
            watch = console.watch(lambda node, alive: events.append((node, alive)), node_expr="world")
            robots.announce("c1")
            robots.announce("world")
            eventually(lambda: events, lambda: console.pump(timeout_s=0.01))
            watch.close()
            robots.withdraw("world")
            assert console.pump(timeout_s=0.05) == 0
            assert events == [("world", True)]


def test_missions_do_not_see_each_others_nodes():
    with peer_pair() as (first, second):
        with Presence(first, "red") as red, Presence(second, "blue") as blue, Presence(second, "red") as red_too:
            blue.watch(lambda node, alive: None)
            red_too.watch(lambda node, alive: None)
            red.announce("c1")
            blue.announce("c1")
            eventually(lambda: red_too.alive == {"c1"}, lambda: red_too.pump(timeout_s=0.01))
            blue.pump()
            # blue sees its own c1 only; red's c1 and blue's c1 are different nodes of different missions
            assert blue.alive == {"c1"}
            blue.withdraw("c1")
            eventually(lambda: blue.alive == set(), lambda: blue.pump(timeout_s=0.01))
            assert red_too.pump(timeout_s=0.05) == 0 and red_too.alive == {"c1"}


def test_bad_or_repeated_ids_are_refused():
    with open_session(build_config(mode="peer", listen=[free_tcp_endpoint()])) as session:
        with Presence(session, "m") as presence:
            presence.announce("c1")
            with pytest.raises(ValueError, match="already announced"):
                presence.announce("c1")
            for bad in ("", "a/b", "c*", " c1"):
                with pytest.raises(ValueError, match="one key chunk"):
                    presence.announce(bad)


def test_a_killed_process_is_seen_gone():
    router = free_tcp_endpoint()
    child_code = textwrap.dedent(f"""
        import sys, time
        from comms.presence import Presence
        from comms.zenoh_config import client_config, open_session
        with open_session(client_config([{router!r}])) as session, Presence(session, "m") as presence:
            presence.announce("doomed")
            print("announced", flush=True)
            time.sleep(60)
    """)
    with open_session(build_config(mode="peer", listen=[router])) as session, Presence(session, "m") as watcher:
        events = []
        watcher.watch(lambda node, alive: events.append((node, alive)))
        child = subprocess.Popen([sys.executable, "-c", child_code], cwd=ROOT, stdout=subprocess.PIPE, text=True,
                                 env={**os.environ, "PYTHONPATH": str(ROOT)})
        try:
            assert child.stdout.readline().strip() == "announced"
            eventually(lambda: ("doomed", True) in events, lambda: watcher.pump(timeout_s=0.01))
            child.send_signal(signal.SIGKILL)
            child.wait(WAIT_S)
            eventually(lambda: ("doomed", False) in events, lambda: watcher.pump(timeout_s=0.01))
        finally:
            child.kill()
            child.wait(WAIT_S)
            child.stdout.close()
        assert events == [("doomed", True), ("doomed", False)]
        assert watcher.alive == set()
