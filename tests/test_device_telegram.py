"""Telegram framing and CRC against the literals of the SICK telegram listing and real drivers."""
import pytest

from presure_addon.device.telegram import (BAD_CHECKSUM, DEVICE_TO_HOST, HOST_TO_DEVICE, build_telegram, crc16,
                                           take_telegram)

# From sick_pls_protocol.md 1.5 (listing tables and driver literals; the three known typos left out).
GOLDEN = [
    "02 00 01 00 10 34 12",  # reset
    "02 80 02 00 91 10 79 30",  # reset confirmation
    "02 80 02 00 92 10 7F 33",  # incorrect command
    "02 00 0A 00 20 00 53 49 43 4B 5F 4C 4D 53 BE C5",  # installation mode SICK_LMS
    "02 00 0A 00 20 00 53 49 43 4B 5F 50 4C 53 CC FC",  # installation mode SICK_PLS
    "02 00 0A 00 20 30 53 49 43 4B 5F 4C 4D 53 EE F5",
    "02 00 02 00 20 24 34 08",  # continuous output
    "02 00 02 00 20 25 35 08",  # values on request
    "02 00 02 00 20 40 50 08",  # 38400 baud
    "02 00 02 00 20 41 51 08",  # 19200
    "02 00 02 00 20 42 52 08",  # 9600
    "02 00 02 00 20 48 58 08",  # 500 k
    "02 00 06 00 20 27 1B 00 2B 01 FF FE",
    "02 00 02 00 30 01 31 18",  # request measured values
    "02 00 01 00 31 15 12",
    "02 00 01 00 32 16 12",
    "02 00 01 00 3A 1E 12",
    "02 80 17 00 BA 4C 4D 53 32 30 30 3B 33 30 31 30 36 33 3B 56 30 32 2E 31 30 20 10 22 61",
    "02 00 02 00 66 00 9C 4E",
    "02 00 02 00 66 01 9D 4E",
    "02 80 03 00 A0 00 10 16 0A",  # mode change success
    "02 81 03 00 A0 00 10 36 1A",  # from device address 1
    "02 00 05 00 7C 00 00 00 00 8F C4",
]


def test_worked_example_crc():
    assert crc16(bytes.fromhex("02 00 02 00 20 24")) == 0x0834


@pytest.mark.parametrize("literal", GOLDEN)
def test_build_reproduces_the_listings_telegrams(literal):
    raw = bytes.fromhex(literal)
    assert build_telegram(raw[4:-2], raw[1]) == raw


def test_take_skips_garbage_and_a_false_start_inside_it():
    reply = bytes.fromhex("02 80 03 00 A0 00 10 16 0A")
    buffer = bytearray(b"\x06\xAA\x02\x80\x05\x00\x15" + reply + b"\x02")  # a false STX claiming 5 bytes
    results = []
    while (found := take_telegram(buffer, DEVICE_TO_HOST)) is not None:
        results.append(found)
    assert results[0] is BAD_CHECKSUM and len(results) == 2
    assert results[-1].payload == reply[4:-2]
    assert results[-1].command == 0xA0 and results[-1].data == b"\x00\x10"
    assert buffer == bytearray(b"\x02")  # a trailing STX may start the next telegram


def test_take_reports_a_bad_checksum_and_then_finds_the_next_telegram():
    good = build_telegram(b"\xA0\x00\x10", DEVICE_TO_HOST)
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    buffer = bytearray(bad + good)
    assert take_telegram(buffer, DEVICE_TO_HOST) is BAD_CHECKSUM
    assert take_telegram(buffer, DEVICE_TO_HOST).payload == b"\xA0\x00\x10"
    assert take_telegram(buffer, DEVICE_TO_HOST) is None


def test_take_waits_for_an_incomplete_telegram_and_ignores_other_addresses():
    good = build_telegram(b"\x30\x01", HOST_TO_DEVICE)
    buffer = bytearray(build_telegram(b"\x31", 0x05) + good[:5])
    assert take_telegram(buffer, HOST_TO_DEVICE) is None
    assert bytes(buffer) == good[:5]
    buffer += good[5:]
    assert take_telegram(buffer, HOST_TO_DEVICE).payload == b"\x30\x01"


def test_take_skips_impossible_lengths():
    buffer = bytearray(b"\x02\x80\x00\x00" + b"\x02\x80\xFF\xFF" + build_telegram(b"\xB0\x00\x00\x10", 0x80))
    assert take_telegram(buffer, DEVICE_TO_HOST).command == 0xB0


def test_build_refuses_empty_or_oversized_payloads():
    with pytest.raises(ValueError):
        build_telegram(b"")
    with pytest.raises(ValueError):
        build_telegram(bytes(813))
