"""Watch a live hrt mission with plain zenoh-python: print every robot's state as it comes.

    python examples/watch.py                      # the launcher's default router and mission
    python examples/watch.py --connect tcp/10.0.0.5:7447 --mission drill --seconds 30

Every message of a mission is a JSON envelope on a key under hrt/<mission>/ (see the README, "The key space"):
{"schema": "hrt.robot_state/1", "sender": "c000", "stamp_s": 12.5, "seq": 40, "data": {...}}.
"""

import argparse
import json
import queue
import time

import zenoh

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
parser.add_argument("--mission", default="default")
parser.add_argument("--credentials", default=None, help="the mission's credentials file (hrt mission prints where)")
parser.add_argument("--user", default="operator", help="who to log in as, with --credentials (default operator)")
parser.add_argument("--seconds", type=float, default=None, help="stop after this many seconds (default: never)")
args = parser.parse_args()

config = zenoh.Config()
config.insert_json5("mode", '"client"')
config.insert_json5("connect/endpoints", json.dumps([args.connect]))
config.insert_json5("scouting/multicast/enabled", "false")
if args.credentials:  # a secured mission: log in to its router
    with open(args.credentials) as f:
        password = json.load(f)["users"][args.user]["password"]
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": args.user, "password": password}))

samples = queue.Queue()  # the callback only enqueues; printing happens here
with zenoh.open(config) as session:
    session.declare_subscriber(f"hrt/{args.mission}/robot/*/state", samples.put)
    end = None if args.seconds is None else time.monotonic() + args.seconds
    while end is None or time.monotonic() < end:
        try:
            sample = samples.get(timeout=0.5)
        except queue.Empty:
            continue
        envelope = json.loads(sample.payload.to_bytes())
        s = envelope["data"]
        print(f"{envelope['stamp_s']:8.1f} s  {s['robot_id']:5} {s['kind']:9} x {s['x_m']:7.1f} y {s['y_m']:7.1f}  "
              f"energy {100 * s['energy_fraction']:5.1f} %  {s['body_mode']:8} {s['need']:12} {s['task']}", flush=True)
