"""Where the commands write: the ``--out`` folder of ``hrt experiment``, ``hrt sweep`` and ``hrt run-mission``,
and the rich tables they print on stdout.

:func:`out_folder` makes that folder *before* the command runs, so that a run of minutes never ends in a
traceback because the folder cannot be made (a parent is a plain file, a read-only or virtual file system): a
folder that cannot be made is a :class:`hrt.errors.UserInputError` naming it and why, at once. If the command
then fails (a bad scenario found later, an interrupt), the folders it made and left empty are removed again,
so a failed command leaves nothing behind.

:func:`print_table` prints a table with no cell cut short ("59.5±1…"): rich shrinks a table to the console's
width and ends what no longer fits with an ellipsis, and off a terminal (a file, a pipe) it takes that width
to be 80 columns. Off a terminal the table is printed at its natural width instead, however wide, so every
number stands whole on its line; on a terminal a cell too wide folds onto the next line. :func:`stdout_console`
is the console those tables go to: off a terminal 130 columns wide (unless ``COLUMNS`` says otherwise), the
width at which the commands' plain lines read well in a file.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from hrt.errors import UserInputError

FILE_WIDTH = 130  # columns of a console off a terminal, for the lines around the tables


def _missing_folders(path: Path) -> list[Path]:
    """The folders ``path.mkdir(parents=True)`` would make, outermost first (checks that what exists is a folder)."""
    missing: list[Path] = []
    for folder in [path, *path.parents]:
        if folder.exists():
            if not folder.is_dir():
                if folder == path:
                    raise UserInputError(f"--out {str(path)!r} exists and is not a directory")
                raise UserInputError(f"--out {str(path)!r}: cannot make the folder: {str(folder)!r} is a file, "
                                     f"not a directory")
            break
        missing.append(folder)
    return missing[::-1]


def make_out_folder(path: Path, files: tuple[str, ...] = ()) -> list[Path]:
    """Make ``path`` (and its missing parents); the folders made, outermost first. UserInputError (one line naming
    the folder and the reason) when it cannot be made or written to, or when one of the ``files`` the command
    will write there is something else than a file (a folder of that name)."""
    for name in files:
        target = path / name
        if target.exists() and not target.is_file():
            raise UserInputError(f"--out {str(path)!r}: {name} there is not a file (a folder?), and the run writes "
                                 f"that file: nothing was run")
    missing = _missing_folders(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"--out {str(path)!r}: cannot make the folder ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise UserInputError(f"--out {str(path)!r}: the folder is not writable")
    return missing


@contextlib.contextmanager
def out_folder(path: Path | None, files: tuple[str, ...] = ()) -> Iterator[Path | None]:
    """``with out_folder(args.out, files):`` around a command's run: the folder is made on entry (nothing when
    ``path`` is None) and the ``files`` it will write there checked (:func:`make_out_folder`); if the body raises,
    the folders made on entry are removed again when still empty."""
    if path is None:
        yield None
        return
    made = make_out_folder(path, files)
    try:
        yield path
    except BaseException:
        for folder in reversed(made):
            try:
                folder.rmdir()
            except OSError:
                break
        raise


def stdout_console():
    """A rich console on stdout: the terminal's width on a terminal, else ``COLUMNS`` or :data:`FILE_WIDTH`."""
    from rich.console import Console

    console = Console()
    if not console.is_terminal and not os.environ.get("COLUMNS", "").isdigit():
        console = Console(width=FILE_WIDTH)
    return console


def print_table(console, table) -> None:
    """Print a rich ``table`` on ``console`` with every cell whole: off a terminal at the table's natural width
    when that is wider than the console; on a terminal with cells that fold rather than end in an ellipsis."""
    if console.is_terminal:
        for column in table.columns:
            if column.overflow == "ellipsis":
                column.overflow = "fold"
        console.print(table)
        return
    from rich.measure import Measurement

    natural = Measurement.get(console, console.options.update_width(1_000_000), table).maximum
    width = console.width  # print(width=...) can only narrow a console: widen it for this table
    console.width = max(width, natural)
    try:
        console.print(table)
    finally:
        console.width = width


def stale_figure_note(out: Path | None, figure: str, no_figure: bool) -> str:
    """A note when ``--no-figure`` leaves an earlier run's ``figure`` in ``out`` beside the new results ("" when
    not): it is not removed (it may be all that is left of that run), but it no longer shows what the folder's
    results say."""
    if out is None or not no_figure or not (out / figure).is_file():
        return ""
    return (f"note: --out {str(out)!r} keeps the {figure} of an earlier run (--no-figure writes none): it does not "
            f"show these results")


def tell(note: str) -> None:
    """A note for the user on stderr, beside the command's output (nothing when ``note`` is empty)."""
    if note:
        print(note, file=sys.stderr)
