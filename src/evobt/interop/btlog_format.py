"""The ``.btlog`` format of BehaviorTree.CPP's ``FileLogger2``, read without BT.CPP.

Groot2 replays these files; evobt writes them (:mod:`evobt.interop.btlog`) and reads them
back, here, to check them and to replay them in ``evobt view``.
"""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

from evobt.errors import EvobtError

MAGIC = b"BTCPP4-FileLogger2"
TRANSITION_BYTES = 9
BTCPP_STATUS = {0: "IDLE", 1: "RUNNING", 2: "SUCCESS", 3: "FAILURE", 4: "SKIPPED"}


@dataclass(frozen=True)
class Transition:
    microseconds: int
    """Since the logger started."""
    uid: int
    status: str


@dataclass(frozen=True)
class BtLog:
    """What a ``.btlog`` holds: the tree's XML (nodes carry ``_uid``), the start time, the transitions."""

    xml: str
    started_microseconds: int
    transitions: tuple[Transition, ...]

    def names(self) -> dict[int, str]:
        """uid -> the ``name`` of each node in the XML (or its tag when unnamed)."""
        root = ElementTree.fromstring(self.xml)
        return {int(node.get("_uid", "0")): node.get("name", node.tag) for node in root.iter() if "_uid" in node.attrib}


def read_btlog(data: bytes) -> BtLog:
    """Parse the bytes of a ``.btlog``: the magic text, a protocol byte, the XML's length (4 bytes)
    and the XML, the start time (8 bytes, microseconds), then 9 bytes per transition:
    6 of time since the start, 2 of node uid, 1 of status (all little-endian)."""
    if not data.startswith(MAGIC):
        raise EvobtError("not a BehaviorTree.CPP log: it does not start with 'BTCPP4-FileLogger2'")
    offset = len(MAGIC) + 1
    try:
        (length,) = struct.unpack_from("<i", data, offset)
        offset += 4
        xml = data[offset : offset + length].decode("utf-8")
        offset += length
        (started,) = struct.unpack_from("<q", data, offset)
        offset += 8
    except (struct.error, UnicodeDecodeError):
        raise EvobtError("a BehaviorTree.CPP log cut short in its header") from None
    if (len(data) - offset) % TRANSITION_BYTES:
        raise EvobtError("a BehaviorTree.CPP log cut short in a transition")
    transitions = []
    for at in range(offset, len(data), TRANSITION_BYTES):
        record = data[at : at + TRANSITION_BYTES]
        status = BTCPP_STATUS.get(record[8])
        if status is None:
            raise EvobtError(f"a BehaviorTree.CPP log with an unknown status {record[8]}")
        transitions.append(Transition(int.from_bytes(record[:6], "little"), int.from_bytes(record[6:8], "little"),
                                      status))
    return BtLog(xml, started, tuple(transitions))
