"""Ask the robots of a live hrt mission for help on a person's behalf with plain zenoh-python, and print the replies.

    python examples/request.py medic1 supplies --units 2
    python examples/request.py medic1 carry --victim 12        # no --victim: the waiting victim nearest to her
    python examples/request.py searcher1 scout --zone west
    python examples/request.py searcher1 escort --duration 40

A request is a JSON envelope of schema hrt.human_request/1 on hrt/<mission>/human/<id>/request; the world
service's needs arbiter answers on hrt/<mission>/human/<id>/reply: refused (and why), or accepted, then assigned
(to which robots), then served or failed.
"""

import argparse
import json
import queue
import time
import uuid

import zenoh

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("human", help="the person's id (medic1 ...)")
parser.add_argument("kind", choices=["supplies", "carry", "scout", "escort"])
parser.add_argument("--victim", type=int, default=None)
parser.add_argument("--zone", default="")
parser.add_argument("--units", type=int, default=1)
parser.add_argument("--duration", type=float, default=60.0, help="escort: seconds after the robot joined")
parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
parser.add_argument("--mission", default="default")
parser.add_argument("--credentials", default=None, help="the mission's credentials file (hrt mission prints where)")
parser.add_argument("--user", default="operator", help="who to log in as, with --credentials (default operator)")
parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for replies")
args = parser.parse_args()

data = {"request_id": f"tool-{uuid.uuid4().hex[:8]}", "human_id": args.human, "kind": args.kind, "victim": args.victim,
        "zone": args.zone, "units": args.units, "duration_s": args.duration}
envelope = {"schema": "hrt.human_request/1", "sender": "request-tool", "stamp_s": 0.0, "seq": 0, "data": data}

config = zenoh.Config()
config.insert_json5("mode", '"client"')
config.insert_json5("connect/endpoints", json.dumps([args.connect]))
config.insert_json5("scouting/multicast/enabled", "false")
if args.credentials:  # a secured mission: log in to its router
    with open(args.credentials) as f:
        password = json.load(f)["users"][args.user]["password"]
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": args.user, "password": password}))

replies = queue.Queue()
with zenoh.open(config) as session:
    session.declare_subscriber(f"hrt/{args.mission}/human/*/reply", replies.put)
    time.sleep(0.2)  # let the subscription reach the router before the request goes out
    session.put(f"hrt/{args.mission}/human/{args.human}/request", json.dumps(envelope))
    print(f"asked for {args.kind} for {args.human} (request {data['request_id']})", flush=True)
    end = time.monotonic() + args.timeout
    while time.monotonic() < end:
        try:
            reply = json.loads(replies.get(timeout=0.2).payload.to_bytes())["data"]
        except queue.Empty:
            continue
        if reply["request_id"] != data["request_id"]:
            continue
        detail = f": {reply['reason']}" if reply.get("reason") else ""
        robots = f" ({', '.join(reply['robots'])})" if reply.get("robots") else ""
        print(f"{reply['status']}{robots}{detail}", flush=True)
        if reply["status"] in ("refused", "served", "failed"):
            break
