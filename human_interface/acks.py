"""Which robots owe an answer to which command, and the lines the operator reads as answers come or do not.

When the console sends a command it :meth:`~AckTracker.expect`\\ s an answer (accepted or rejected) from every
robot the target named at that moment. :meth:`~AckTracker.on_ack` turns each ack into its line (accepted /
rejected with the reason / done, per robot); :meth:`~AckTracker.overdue` names, once, every robot that has not
answered by the deadline. Time is whatever clock the caller reads (the console uses real seconds); nothing
here reads one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hrt.messages import Ack

DEFAULT_ACK_TIMEOUT_S = 2.0


@dataclass
class Pending:
    command_id: str
    text: str  # the command as the operator typed it (normalised)
    waiting: set[str]  # robots that have not answered yet
    deadline_s: float
    answered: dict[str, str] = field(default_factory=dict)  # robot -> its latest status


class AckTracker:
    def __init__(self, timeout_s: float = DEFAULT_ACK_TIMEOUT_S) -> None:
        if not timeout_s > 0:
            raise ValueError(f"an ack timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = timeout_s
        self.commands: dict[str, Pending] = {}

    def expect(self, command_id: str, text: str, robots: tuple[str, ...], now_s: float) -> None:
        self.commands[command_id] = Pending(command_id, text, set(robots), now_s + self.timeout_s)

    def on_ack(self, ack: Ack) -> str:
        """The line for ``ack`` (also for acks of commands this console did not send)."""
        pending = self.commands.get(ack.command_id)
        if pending is not None:
            pending.waiting.discard(ack.robot_id)
            pending.answered[ack.robot_id] = ack.status
        text = pending.text if pending is not None else f"{ack.verb} ({ack.command_id}{', by ' + ack.operator if ack.operator else ''})"
        line = f"{ack.robot_id}: {text}: {ack.status}"
        return f"{line}: {ack.reason}" if ack.status == "rejected" and ack.reason else line

    def overdue(self, now_s: float) -> list[str]:
        """One line per command with robots silent past its deadline (each command reported once)."""
        lines = []
        for pending in self.commands.values():
            if pending.waiting and now_s >= pending.deadline_s:
                silent = ", ".join(sorted(pending.waiting))
                lines.append(f"no answer to {pending.text} ({pending.command_id}) within {self.timeout_s:g} s from: {silent}")
                pending.waiting.clear()
        return lines

    def outstanding(self) -> bool:
        """Some robot still owes an answer (and its deadline has not passed)."""
        return any(p.waiting for p in self.commands.values())
