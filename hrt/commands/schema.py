"""``hrt schema [TYPE]``: the JSON Schema of every message on the bus (generated from the message types).

Without TYPE it lists the schema names and what each carries; with one (``hrt.robot_state/1``, or just
``robot_state``) it prints that envelope's JSON Schema; ``--all`` prints every one as one JSON document.
"""

from __future__ import annotations

import argparse

HELP = "print the JSON Schema of a bus message (the envelope and its data), or list them all"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("type", nargs="?", help="schema name (hrt.robot_state/1) or short name (robot_state)")
    parser.add_argument("--all", action="store_true", help="every schema, as one JSON object keyed by name")


def run(args: argparse.Namespace) -> int:
    import json

    from hrt.envelope import json_schema, schemas
    from hrt.errors import UserInputError
    from hrt.messages import MESSAGE_TYPES

    by_name = {t.SCHEMA: t for t in MESSAGE_TYPES}
    if args.all:
        print(json.dumps(schemas(MESSAGE_TYPES), indent=2))
        return 0
    if args.type is None:
        width = max(len(n) for n in by_name)
        for name, kind in by_name.items():
            doc = (kind.__doc__ or "").strip().splitlines()
            print(f"{name:{width}}  {doc[0] if doc else ''}")
        return 0
    wanted = args.type if "/" in args.type else next(
        (n for n in by_name if n.split(".", 1)[1].split("/")[0] == args.type), args.type)
    if wanted not in by_name:
        raise UserInputError(f"unknown message type {args.type!r} (see `hrt schema` for the list)")
    print(json.dumps(json_schema(by_name[wanted]), indent=2))
    return 0
