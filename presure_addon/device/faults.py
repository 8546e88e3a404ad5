"""Faults the simulated PLS injects, parsed from e.g. `crc=0.05,drop=0.05,nak=0.1,baud=38400`.

Probabilities apply to each telegram the device sends (crc, drop, extra) or each good request it
receives (nak). Counts are fans served before the device goes silent or its port disappears.
"""
from __future__ import annotations

import random
from collections import Counter
from dataclasses import dataclass, fields

from .pls import BAUD_CODES, POWER_ON_BAUD


@dataclass(frozen=True)
class Faults:
    crc: float = 0.0  # a sent telegram's CRC is wrong
    drop: float = 0.0  # one byte of a reply (its ACK included) is lost
    extra: float = 0.0  # 1-8 garbage bytes are inserted into a reply
    nak: float = 0.0  # a good request is answered by NAK, as if it had been damaged on the line
    silent_after: int | None = None  # after this many fans the device stops answering
    vanish_after: int | None = None  # after this many fans the serial port disappears
    baud: int = POWER_ON_BAUD  # the rate the device is at when the simulation starts
    seed: int = 0

    @classmethod
    def parse(cls, spec: str) -> "Faults":
        """`name=value` pairs separated by commas; names as the fields, '-' or '_' alike."""
        kinds = {f.name: f for f in fields(cls)}
        values = {}
        for item in filter(None, (part.strip() for part in spec.split(","))):
            name, sep, text = item.partition("=")
            name = name.strip().replace("-", "_")
            if not sep or name not in kinds:
                raise ValueError(f"fault '{item}' is not one of {', '.join(kinds)} as name=value")
            try:
                values[name] = (float if kinds[name].type == "float" else int)(text)
            except ValueError:
                raise ValueError(f"fault '{item}' needs a number") from None
        faults = cls(**values)
        if faults.baud not in BAUD_CODES:
            raise ValueError(f"fault baud={faults.baud} is not one of {sorted(BAUD_CODES)}")
        if not all(0.0 <= p <= 1.0 for p in (faults.crc, faults.drop, faults.extra, faults.nak)):
            raise ValueError("fault probabilities must be within 0..1")
        return faults

    def damage(self, parts: list[bytes], rng: random.Random, injected: Counter) -> list[bytes]:
        """`parts` of one reply (e.g. the ACK byte, then the telegram) as they reach the host."""
        parts = [bytearray(part) for part in parts]
        if rng.random() < self.crc:
            parts[-1][-1] ^= 1 + rng.randrange(255)  # the CRC's high byte
            injected["crc"] += 1
        if rng.random() < self.drop:
            part, at = _locate(parts, rng.randrange(sum(map(len, parts))))
            del part[at]
            injected["drop"] += 1
        if rng.random() < self.extra:
            part, at = _locate(parts, rng.randrange(sum(map(len, parts)) + 1))
            part[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
            injected["extra"] += 1
        return [bytes(part) for part in parts]


def _locate(parts: list[bytearray], index: int) -> tuple[bytearray, int]:
    """The part holding byte `index` of all parts joined, and the index within it."""
    for part in parts:
        if index < len(part):
            return part, index
        index -= len(part)
    return parts[-1], len(parts[-1])  # just past the end
