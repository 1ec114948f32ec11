"""The one exception type for a user's mistake (a bad flag, profile, scenario or file), and how its message quotes
what the user wrote.

The command line catches :class:`UserInputError`, prints its message on one line and exits with code 2;
anything else is a bug and keeps its traceback. :func:`as_toml` writes a value read from a TOML file back the
way the file spells it (``true``, not Python's ``True``), for messages that quote the offending value;
:func:`read_user_text` reads a file a user named (a profile, a scenario, a map) as UTF-8 text, or says in one
line why it cannot (not UTF-8 text, a folder, unreadable).
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any


class UserInputError(Exception):
    """Bad input from a user: the message names the field or file and the offending value."""


def as_toml(value: Any) -> str:
    """``value`` (as :mod:`tomllib` gives it) in TOML's own spelling: true, "text", [1, 2], {a = 1}."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string is a JSON string
    if isinstance(value, list):
        return "[" + ", ".join(as_toml(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{key} = {as_toml(v)}" for key, v in value.items()) + "}"
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    return repr(value)


def read_user_text(path: str | Path, what: str) -> str:
    """The text of the file ``path`` (a ``what``: "profile", "scenario"...); UserInputError naming the file and why
    when it cannot be read or is not UTF-8 text (TOML files are UTF-8 by definition)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise UserInputError(f"{path}: cannot read {what}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at "
                             f"offset {exc.start}); TOML files are UTF-8") from None
    except OSError as exc:
        raise UserInputError(f"{path}: cannot read {what}: {exc.strerror or type(exc).__name__}") from None
