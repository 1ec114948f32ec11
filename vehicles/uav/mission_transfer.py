"""The MAVLink mission protocol on the vehicle side: upload, download, clear.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT for each seq -> MISSION_ITEM_INT (or legacy MISSION_ITEM) ...
-> MISSION_ACK. Each item is validated as it arrives (``vehicles.uav.mission.validate_item``); the first bad
one ends the transfer with its MAV_MISSION_RESULT and a STATUSTEXT, and the stored mission stays as it was.
A request unanswered for ``RETRY_S`` of mission time is repeated, up to ``MAX_RETRIES`` times, then the upload
is cancelled. Download: MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT/REQUEST -> MISSION_ITEM_INT.
Only the plain mission type is kept; fence and rally transfers get MAV_MISSION_UNSUPPORTED.

One upload at a time, bound to the ground station that started it (system and component id): while it is in
flight, items from anyone else are answered MAV_MISSION_DENIED and never stored, and another station's
MISSION_COUNT or MISSION_CLEAR_ALL is refused the same way (with a STATUSTEXT naming the uploader); the
uploader itself may start again. Downloads are served to anyone meanwhile (the stored mission changes only
when an upload completes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from vehicles.uav.geo import LocalFrame
from vehicles.uav import mission as m
from vehicles.uav.params import ParameterTable

MISSION_TYPE_MISSION = 0
RETRY_S = 1.5
MAX_RETRIES = 5


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    items: list[m.MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    retries: int = 0


class MissionTransfer:
    """Speaks the mission protocol; the owner keeps the mission and says whether an upload may replace it."""

    def __init__(
        self,
        mav,
        frame: LocalFrame,
        params: ParameterTable,
        *,
        get_items: Callable[[], list[m.MissionItem]],
        set_items: Callable[[list[m.MissionItem]], None],
        upload_refusal: Callable[[], str | None],
        statustext: Callable[[int, str], None],
    ) -> None:
        self.mav = mav
        self.frame = frame
        self.params = params
        self._get_items = get_items
        self._set_items = set_items
        self._upload_refusal = upload_refusal
        self._statustext = statustext
        self._upload: _Upload | None = None
        self.handlers = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item_int,
            "MISSION_ITEM": self._on_item_float,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_ACK": self._on_ack,
        }

    @property
    def uploading(self) -> bool:
        return self._upload is not None

    def tick(self, now_s: float) -> None:
        upload = self._upload
        if upload is None or now_s - upload.last_request_s < RETRY_S:
            return
        if upload.retries >= MAX_RETRIES:
            self._upload = None
            self._ack(upload.partner, m.MISSION_OPERATION_CANCELLED)
            self._statustext(4, "Mission upload timed out")
            return
        upload.retries += 1
        self._request(upload, now_s)

    # -- upload ---------------------------------------------------------------------------------------------

    def _on_count(self, msg, now_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION:
            self._ack(partner, m.MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self._busy_with_another(partner, "upload"):
            return
        refusal = self._upload_refusal()
        if refusal is not None:
            self._ack(partner, m.MISSION_ERROR)
            self._statustext(4, f"Mission upload refused: {refusal}")
            return
        if msg.count > m.MAX_MISSION_ITEMS:
            self._ack(partner, m.MISSION_NO_SPACE)
            self._statustext(4, f"Mission of {msg.count} items refused: at most {m.MAX_MISSION_ITEMS}")
            return
        if msg.count == 0:
            self._upload = None
            self._set_items([])
            self._ack(partner, m.MISSION_ACCEPTED)
            return
        self._upload = _Upload(partner, msg.count)
        self._request(self._upload, now_s)

    def _on_item_int(self, msg, now_s: float) -> None:
        self._on_item(msg, msg.x, msg.y, now_s)

    def _on_item_float(self, msg, now_s: float) -> None:
        self._on_item(msg, _deg_e7(msg.x), _deg_e7(msg.y), now_s)

    def _on_item(self, msg, x: int, y: int, now_s: float) -> None:
        upload = self._upload
        if upload is None or getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION:
            return
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if sender != upload.partner:  # not the uploader's: it must not become part of its mission
            self._ack(sender, m.MISSION_DENIED)
            return
        expected = len(upload.items)
        if msg.seq != expected:
            if msg.seq < expected:
                return  # a duplicate of an item already stored: our request crossed it
            self._request(upload, now_s)
            return
        item = m.MissionItem(
            seq=msg.seq, frame=msg.frame, command=msg.command, autocontinue=msg.autocontinue,
            param1=msg.param1, param2=msg.param2, param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
        )
        try:
            m.validate_item(item, self.frame, self.params)
        except m.MissionItemError as exc:
            self._upload = None
            self._ack(upload.partner, exc.result)
            self._statustext(4, f"Mission rejected: {exc.reason}")
            return
        upload.items.append(item)
        upload.retries = 0
        if len(upload.items) < upload.count:
            self._request(upload, now_s)
            return
        self._upload = None
        self._set_items(upload.items)
        self._ack(upload.partner, m.MISSION_ACCEPTED)
        self._statustext(6, f"Mission of {len(upload.items)} items accepted")

    def _request(self, upload: _Upload, now_s: float) -> None:
        upload.last_request_s = now_s
        seq = len(upload.items)
        self.mav.send(self.mav.mission_request_int_encode(upload.partner[0], upload.partner[1], seq, MISSION_TYPE_MISSION))

    # -- download and clear ---------------------------------------------------------------------------------

    def _on_request_list(self, msg, now_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION:
            self._ack(partner, m.MISSION_UNSUPPORTED, msg.mission_type)
            return
        self.mav.send(self.mav.mission_count_encode(partner[0], partner[1], len(self._get_items()), MISSION_TYPE_MISSION))

    def _on_request(self, msg, now_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION:
            self._ack(partner, m.MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self._upload is not None and self._upload.partner == partner:
            return  # its upload is in flight: a request from it now crossed one of ours
        items = self._get_items()
        if not 0 <= msg.seq < len(items):
            self._ack(partner, m.MISSION_INVALID_SEQUENCE)
            return
        it = items[msg.seq]
        self.mav.send(
            self.mav.mission_item_int_encode(
                partner[0], partner[1], it.seq, it.frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, MISSION_TYPE_MISSION,
            )
        )

    def _on_clear_all(self, msg, now_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "mission_type", 0) not in (MISSION_TYPE_MISSION, 255):
            self._ack(partner, m.MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self._busy_with_another(partner, "clear"):
            return
        refusal = self._upload_refusal()
        if refusal is not None:
            self._ack(partner, m.MISSION_ERROR)
            self._statustext(4, f"Mission clear refused: {refusal}")
            return
        self._upload = None
        self._set_items([])
        self._ack(partner, m.MISSION_ACCEPTED)

    def _on_ack(self, msg, now_s: float) -> None:
        pass  # the ground station's ACK ends a download; nothing to release

    def _busy_with_another(self, partner: tuple[int, int], what: str) -> bool:
        """An upload from another ground station is in flight: ``partner``'s upload or clear is refused
        (MAV_MISSION_DENIED, "not accepting mission commands from this partner") and that upload goes on."""
        upload = self._upload
        if upload is None or upload.partner == partner:
            return False
        self._ack(partner, m.MISSION_DENIED)
        self._statustext(4, f"Mission {what} refused: an upload from {upload.partner[0]}/{upload.partner[1]} "
                            f"is in progress")
        return True

    def _ack(self, partner: tuple[int, int], result: int, mission_type: int = MISSION_TYPE_MISSION) -> None:
        self.mav.send(self.mav.mission_ack_encode(partner[0], partner[1], result, mission_type))


def _deg_e7(degrees: float) -> int:
    """Legacy MISSION_ITEM's float degrees as degE7; NaN or infinite becomes a value the checks refuse (out of range)."""
    return round(degrees * 1e7) if math.isfinite(degrees) else 2**31
