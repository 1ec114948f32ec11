"""The operator console's two front ends over one :class:`~human_interface.session.OperatorSession`.

:func:`run_console` is the entry point (``hrt console`` and the mission launcher call it):

* **on a terminal**, a full-screen prompt_toolkit application: the live robot table and the score at the top,
  the console's lines (acks, timeouts, views) in the middle, the input line with completion (Tab) and history
  (Up/Down) at the bottom, and a help line. A full-screen layout rather than ``patch_stdout``: the table is
  redrawn in place several times a second, which printing above the prompt cannot do without scrolling it
  away, and the input line is its own window, so nothing that arrives disturbs what the operator types.
  **Ctrl-X sends ``estop all``** at once; ``quit`` or Ctrl-D on an empty line leaves.
* **without a terminal** (``script`` given, or ``input`` that is not a terminal), the same commands one line at a
  time, each echoed as ``> line`` before what it prints (an order's line waits for every targeted robot's
  answer, or the ack timeout, before the next line runs); ``wait S`` and ``expect ROBOT MODE [within S]`` make a
  scripted run. Exit code: 0 when every line ran and every expectation held; 1 at the first expectation that
  fails (the script stops there, naming it); 2 when a line was rejected (the script went on to its end).
  At the end it waits for the answers still owed (at most the ack timeout).
"""

from __future__ import annotations

import asyncio
import sys
from collections import deque
from collections.abc import Iterable
from typing import TextIO

from hrt.bus import Bus
from hrt.messages import MissionConstants
from human_interface.session import BAD, MAX_LINE_CHARS, QUIT, TEAM_WAIT_S, OperatorSession

POLL_S = 0.02
OUTPUT_KEPT = 2000
HELP_LINE = " Tab: complete   Up/Down: history   Ctrl-X: ESTOP ALL   help: commands   quit or Ctrl-D: leave "
HELP_LINE_MISSION = " Tab: complete   Up/Down: history   Ctrl-X: ESTOP ALL   help: commands   quit or Ctrl-D: END MISSION "


def run_console(
    bus: Bus | None,
    constants: MissionConstants | None,
    operator: str,
    script: str | Iterable[str] | None = None,
    input: TextIO | None = None,  # noqa: A002 - the name the launcher passes
    output: TextIO | None = None,
    until=None,
    **session_options,
) -> int:
    """Run the console on ``bus`` for ``operator``; the exit code (see the module docstring).

    ``script``: a file path or lines to run without a terminal. Otherwise ``input`` (default stdin) is read line by
    line when it is not a terminal, and a terminal gets the full-screen console. ``session_options`` go to
    :class:`~human_interface.session.OperatorSession` (``clock``, ``ack_timeout_s``, ``link_up``, ``connect``,
    ``where``, ``zones``). ``until()``, polled by the terminal console, returns a line when the console should close by
    itself (the mission launcher's: the mission is over). The bus stays the caller's to close.
    """
    input = sys.stdin if input is None else input
    output = sys.stdout if output is None else output
    if isinstance(script, str):
        with open(script, encoding="utf-8") as lines:
            return _run_lines(bus, constants, operator, lines, output, session_options)
    if script is not None:
        return _run_lines(bus, constants, operator, script, output, session_options)
    if not (input.isatty() and output.isatty()):
        return _run_lines(bus, constants, operator, input, output, session_options)
    return _run_terminal(bus, constants, operator, session_options, until=until)


# -- without a terminal --------------------------------------------------------------------------------------


def _run_lines(bus, constants, operator, lines: Iterable[str], output: TextIO, options: dict) -> int:
    def emit(text: str) -> None:
        output.write(text + "\n")
        output.flush()

    # a script may start before its mission's world: its first line about robots waits for the team
    session = OperatorSession(bus, operator, emit, constants=constants, **{"team_wait_s": TEAM_WAIT_S, **options})
    try:
        session.poll(timeout_s=0.1)  # what the mission says first (states, acks)
        for raw in lines:
            line = raw.rstrip("\n")
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            emit(f"> {line.strip()}")
            result = session.execute(line)
            while session.busy() or session.outstanding():  # a timer, or answers owed to an order just sent
                session.poll(timeout_s=POLL_S)
            session.poll()
            if session.failed:
                return 1
            if result == QUIT:
                break
        while session.outstanding():
            session.poll(timeout_s=POLL_S)
        session.poll()
        return 2 if session.bad_lines else 0
    finally:
        session.close()


# -- on a terminal -------------------------------------------------------------------------------------------


def _run_terminal(bus, constants, operator, options: dict, until=None) -> int:
    from prompt_toolkit.application import Application
    from prompt_toolkit.auto_suggest import AutoSuggestFromHistory
    from prompt_toolkit.buffer import Buffer
    from prompt_toolkit.completion import Completer, Completion
    from prompt_toolkit.filters import Condition
    from prompt_toolkit.formatted_text import ANSI
    from prompt_toolkit.history import InMemoryHistory
    from prompt_toolkit.key_binding import KeyBindings
    from prompt_toolkit.layout import Float, FloatContainer, HSplit, Layout, Window
    from prompt_toolkit.layout.controls import BufferControl, FormattedTextControl
    from prompt_toolkit.layout.dimension import Dimension
    from prompt_toolkit.layout.menus import CompletionsMenu
    from prompt_toolkit.layout.processors import BeforeInput
    from rich.console import Group

    from human_interface import view
    from human_interface.commands import complete

    lines: deque[str] = deque(maxlen=OUTPUT_KEPT)
    app_ref: list = []

    def emit(text: str) -> None:
        lines.extend(text.split("\n"))
        if app_ref:
            app_ref[0].invalidate()

    session = OperatorSession(bus, operator, emit, constants=constants, **options)

    class CommandCompleter(Completer):
        def get_completions(self, document, complete_event):
            before = document.text_before_cursor
            word = document.get_word_before_cursor(WORD=True)
            for candidate in complete(before, session.roster()):
                yield Completion(candidate, start_position=-len(word))

    def accept(buffer: Buffer) -> bool:
        text = buffer.text
        if text.strip():
            emit(f"> {text.strip()}")
            if session.execute(text) == QUIT:
                app.exit(result=0)
        return False  # clear the line (it is in the history)

    # completions while typing only for a line being typed (not for the empty line after Enter, where a late
    # menu hid the acks; not for a paste of a thousand characters, which then took minutes to take in)
    typing = Condition(lambda: 0 < len(entry.text) < 80)
    entry = Buffer(multiline=False, completer=CommandCompleter(), complete_while_typing=typing,
                   history=InMemoryHistory(), auto_suggest=AutoSuggestFromHistory(), accept_handler=accept)

    tab_asked = [False]  # the operator pressed Tab: a menu on the empty line is theirs

    def cut(buffer: Buffer) -> None:
        tab_asked[0] = False
        # a line longer than any command is refused whole at Enter (OperatorSession.execute); it need not grow
        if len(buffer.text) > MAX_LINE_CHARS + 1:
            buffer.text = buffer.text[:MAX_LINE_CHARS + 1]
    entry.on_text_changed += cut

    def width() -> int:
        return app.output.get_size().columns if app_ref else 120

    def table_text():
        parts = [view.robot_table(session.snapshot)]
        if session.snapshot.people:
            parts.append(view.people_table(session.snapshot))
        parts.append(view.score_line(session.snapshot))
        return ANSI(view.to_ansi(Group(*parts), width=width()))

    def output_text():
        rows = max(app.output.get_size().rows - _table_rows() - 3, 3) if app_ref else 10
        return ANSI("\n".join(list(lines)[-rows:]))

    def _table_rows() -> int:
        people = len(session.snapshot.people) + 5 if session.snapshot.people else 0
        return len(session.snapshot.states) + 6 + people

    bindings = KeyBindings()

    @bindings.add("tab")
    def _complete(event) -> None:
        tab_asked[0] = True
        if entry.complete_state:
            entry.complete_next()
        else:
            entry.start_completion(select_first=True)

    @bindings.add("c-x", eager=True)
    def _estop_all(event) -> None:
        emit("> estop all   (Ctrl-X)")
        if session.execute("estop all") == BAD:
            emit("estop all was NOT sent")

    @bindings.add("c-d")
    def _leave(event) -> None:
        if not entry.text:
            event.app.exit(result=0)
        else:
            entry.delete()

    @bindings.add("c-c")
    def _clear(event) -> None:
        entry.reset()

    body = HSplit([
        Window(FormattedTextControl(table_text), height=lambda: Dimension.exact(_table_rows()), wrap_lines=False),
        Window(height=1, char="-"),
        Window(FormattedTextControl(output_text), wrap_lines=True),
        Window(BufferControl(entry, input_processors=[BeforeInput(f"{operator}> ")]), height=1),
        Window(FormattedTextControl(HELP_LINE_MISSION if session.quit_ends_mission else HELP_LINE), height=1,
               style="reverse"),
    ])
    root = FloatContainer(body, floats=[Float(xcursor=True, ycursor=True, content=CompletionsMenu(max_height=8))])
    app = Application(layout=Layout(root, focused_element=entry), key_bindings=bindings, full_screen=True,
                      refresh_interval=0.25, mouse_support=False)
    app_ref.append(app)
    emit(f"hrt console: operator {operator}; type help, Tab completes; Ctrl-X stops every robot")

    async def pump() -> None:
        while True:
            before = (len(lines), len(session.snapshot.states))
            if not entry.text and entry.complete_state is not None and not tab_asked[0]:
                # a completion of the line just sent, come late over the empty one (and over the acks)
                entry.cancel_completion()
                app.invalidate()
            session.poll()
            if (len(lines), len(session.snapshot.states)) != before:
                app.invalidate()
            ended = until() if until is not None else None
            if ended:
                emit(ended)
                app.invalidate()
                await asyncio.sleep(1.0)  # let the operator read why
                app.exit(result=0)
                return
            await asyncio.sleep(POLL_S)

    async def main() -> int:
        task = asyncio.ensure_future(pump())
        try:
            return await app.run_async()
        finally:
            task.cancel()

    try:
        return int(asyncio.run(main()) or 0)
    finally:
        session.close()
