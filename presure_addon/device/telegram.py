"""SICK telegram framing and CRC (LMS2xx telegram listing section 4.2 and 9; the PLS uses the same).

A telegram is STX, address, length (little-endian, counts the payload), payload, CRC (little-endian).
The payload is the command byte and its data; in replies the last data byte is the status byte.
Host -> device telegrams carry the device address (0 = broadcast); replies carry address + 0x80.
"""
from __future__ import annotations

from dataclasses import dataclass

STX = 0x02
ACK = 0x06
NAK = 0x15
HOST_TO_DEVICE = 0x00
DEVICE_TO_HOST = 0x80
MAX_PAYLOAD = 812  # the longest LMS reply; the PLS's are shorter
REPLY_OFFSET = 0x80  # a reply's command byte is the request's + 0x80
REJECTED = 0x92  # "not acknowledge, incorrect command": a good frame with a command the device refuses


@dataclass(frozen=True)
class Telegram:
    address: int
    payload: bytes  # command byte first

    @property
    def command(self) -> int:
        return self.payload[0]

    @property
    def data(self) -> bytes:
        return self.payload[1:]


class BadChecksum:
    """What `take_telegram` returns for a complete frame whose CRC is wrong (its STX is dropped)."""


BAD_CHECKSUM = BadChecksum()


def crc16(data: bytes) -> int:
    """SICK's CRC: one shift per byte (not per bit), XOR with (previous byte << 8 | byte), poly 0x8005."""
    crc = 0
    previous = 0
    for byte in data:
        if crc & 0x8000:
            crc = ((crc & 0x7FFF) << 1) ^ 0x8005
        else:
            crc = (crc << 1) & 0xFFFF
        crc ^= (previous << 8) | byte
        previous = byte
    return crc


def build_telegram(payload: bytes, address: int = HOST_TO_DEVICE) -> bytes:
    if not 1 <= len(payload) <= MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes")
    head = bytes([STX, address]) + len(payload).to_bytes(2, "little") + payload
    return head + crc16(head).to_bytes(2, "little")


def take_telegram(buffer: bytearray, address: int):
    """Remove the first valid telegram for `address` from `buffer`, dropping garbage before it.

    Returns the Telegram; BAD_CHECKSUM after dropping the STX of a complete frame with a wrong CRC
    (call again to rescan from the next byte, which is how a false STX inside garbage is survived);
    or None when the buffer holds no complete candidate (an incomplete one is left at its front).
    """
    while True:
        start = _find_start(buffer, address)
        del buffer[:start]
        if len(buffer) < 4:
            return None
        length = int.from_bytes(buffer[2:4], "little")
        if not 1 <= length <= MAX_PAYLOAD:
            del buffer[0]
            continue
        end = 4 + length + 2
        if len(buffer) < end:
            return None
        frame = bytes(buffer[:end])
        if crc16(frame[:-2]) != int.from_bytes(frame[-2:], "little"):
            del buffer[0]
            return BAD_CHECKSUM
        del buffer[:end]
        return Telegram(address, frame[4:-2])


def _find_start(buffer: bytearray, address: int) -> int:
    """Index of the first STX followed by `address`, or of a trailing lone STX, or len(buffer)."""
    index = buffer.find(STX)
    while index != -1:
        if index + 1 == len(buffer) or buffer[index + 1] == address:
            return index
        index = buffer.find(STX, index + 1)
    return len(buffer)
