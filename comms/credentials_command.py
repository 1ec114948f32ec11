"""``hrt credentials FILE --mission NAME``: a mission's logins for a router and nodes started by hand.

``hrt mission`` writes its mission's credentials itself; a mission started node by node (``python -m
comms.router``, ``hrt world``, ``hrt robot``, ``hrt console``) needs them written first. This writes a new file
(0600, random passwords, the router's dictionary beside it: :func:`comms.zenoh_auth.create_credentials`) with
the users ``operator`` (or those named with ``--operator``), ``robot`` and ``world``, and prints how each part logs
in; ``--add-operator NAME`` adds an operator to an existing file and prints the new password.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "write a mission's logins (credentials file) for a router and nodes started by hand, or add an operator"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from comms.zenoh_flags import mission_arg

    parser.add_argument("file", type=Path, help="the credentials file to write (JSON, 0600)")
    parser.add_argument("--mission", type=mission_arg, default=None, metavar="NAME",
                        help="the mission these logins are for (needed for a new file)")
    parser.add_argument("--operator", action="append", default=None, metavar="NAME",
                        help="an operator's user name (repeatable; default: operator)")
    parser.add_argument("--add-operator", default=None, metavar="NAME",
                        help="add this operator to an existing file and print its password")


def run(args: argparse.Namespace) -> int:
    from comms.zenoh_auth import add_operator, create_credentials
    from hrt.errors import UserInputError

    path: Path = args.file
    if args.add_operator is not None:
        if not path.is_file():
            raise UserInputError(f"{str(path)!r} not found: write it first (hrt credentials FILE --mission NAME)")
        password = add_operator(path, args.add_operator)
        print(f"added operator {args.add_operator!r} to {path}; password: {password}")
        print("restart the mission's router: it reads its users when it starts")
        return 0
    if args.mission is None:
        raise UserInputError("--mission NAME is needed to write new credentials")
    if path.exists():
        raise UserInputError(f"{str(path)!r} exists: its logins stay as they are (--add-operator NAME adds one)")
    if not path.parent.is_dir():
        raise UserInputError(f"no folder {str(path.parent)!r} to write {path.name!r} in")
    try:
        credentials = create_credentials(path, args.mission, operators=tuple(args.operator or ("operator",)))
    except ValueError as exc:
        raise UserInputError(str(exc)) from None
    operators = [name for name, user in credentials.users.items() if user.role == "operator"]
    print(f"wrote {path} for mission {args.mission!r} (users {', '.join(operators)}, robot, world; mode 0600)")
    print(f"  router:  python -m comms.router --listen tcp/0.0.0.0:7447 --credentials {path}")
    print(f"  world:   hrt world --mission {args.mission} --credentials {path} --user world ...")
    print(f"  robots:  hrt robot --mission {args.mission} --credentials {path} --user robot ...")
    print(f"  console: hrt console --mission {args.mission} --credentials {path} --operator {operators[0]}")
    return 0
