"""Command a robot of a live hrt mission with plain zenoh-python, and print its acknowledgements.

    python examples/command.py pause c000
    python examples/command.py goto c001 5 40          # x_m y_m in the mission's local frame
    python examples/command.py resume carrier           # a kind, or all
    python examples/command.py estop all --operator alice

A command is a JSON envelope of schema hrt.command/1 on hrt/<mission>/robot/<target>/cmd; every robot it
names answers on hrt/<mission>/robot/<id>/ack with accepted, rejected (and why) or done.
"""

import argparse
import json
import queue
import time
import uuid

import zenoh

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("verb", choices=["pause", "resume", "abort", "goto", "return", "estop", "release"])
parser.add_argument("target", help="a robot id (c000), a kind (carrier, supplier, observer) or all")
parser.add_argument("xy", nargs="*", type=float, help="x_m y_m for goto")
parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
parser.add_argument("--mission", default="default")
parser.add_argument("--credentials", default=None, help="the mission's credentials file (hrt mission prints where)")
parser.add_argument("--user", default="operator", help="who to log in as, with --credentials (default operator)")
parser.add_argument("--operator", default="example")
parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the acks")
args = parser.parse_args()

data = {"command_id": uuid.uuid4().hex[:8], "verb": args.verb, "target": args.target, "operator": args.operator}
if args.verb == "goto":
    data["x_m"], data["y_m"] = args.xy
envelope = {"schema": "hrt.command/1", "sender": args.operator, "stamp_s": 0.0, "seq": 0, "data": data}

config = zenoh.Config()
config.insert_json5("mode", '"client"')
config.insert_json5("connect/endpoints", json.dumps([args.connect]))
config.insert_json5("scouting/multicast/enabled", "false")
if args.credentials:  # a secured mission: log in to its router
    with open(args.credentials) as f:
        password = json.load(f)["users"][args.user]["password"]
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": args.user, "password": password}))

acks = queue.Queue()
with zenoh.open(config) as session:
    session.declare_subscriber(f"hrt/{args.mission}/robot/*/ack", acks.put)
    time.sleep(0.2)  # let the subscription reach the router before the command goes out
    session.put(f"hrt/{args.mission}/robot/{args.target}/cmd", json.dumps(envelope))
    print(f"sent {args.verb} to {args.target} (command {data['command_id']})", flush=True)
    end = time.monotonic() + args.timeout
    answered = set()
    while time.monotonic() < end:
        try:
            ack = json.loads(acks.get(timeout=0.2).payload.to_bytes())["data"]
        except queue.Empty:
            continue
        if ack["command_id"] != data["command_id"]:
            continue
        reason = f": {ack['reason']}" if ack["reason"] else ""
        print(f"{ack['robot_id']}: {ack['status']}{reason}", flush=True)
        if ack["status"] in ("done", "rejected"):
            answered.add(ack["robot_id"])
        if args.target not in ("all", "carrier", "supplier", "observer") and args.target in answered:
            break
