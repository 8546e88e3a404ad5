"""Measured-value telegrams: value words, flags, error values, sizes and beam angles."""
import numpy as np
import pytest

from presure_addon.device.measurement import (DAZZLE, PROTECTIVE_FIELD, WARNING_FIELD, MeasurementFormatError,
                                              beam_angles, decode_fan, encode_fan)
from presure_addon.device.telegram import DEVICE_TO_HOST, build_telegram


def test_a_fan_survives_encoding_with_its_flags():
    words = np.array([123, 456 | DAZZLE, 789 | WARNING_FIELD, 50 | WARNING_FIELD | PROTECTIVE_FIELD], np.uint16)
    fan = decode_fan(encode_fan(words, status=0x10))
    assert fan.status == 0x10
    assert fan.range_cm.tolist() == [123, 456, 789, 50]
    assert fan.dazzle.tolist() == [False, True, False, False]
    assert fan.warning_field.tolist() == [False, False, True, True]
    assert fan.protective_field.tolist() == [False, False, False, True]


def test_error_values_no_return_and_dazzle_are_not_valid():
    words = np.array([0, 1, 5000, 5001, 5105, 5110, 0x1FF7, 0x1FFE, 0x1FFF, 300 | DAZZLE,
                      300 | PROTECTIVE_FIELD], np.uint16)
    assert decode_fan(encode_fan(words)).valid.tolist() == [False, True, True, False, False, False, False,
                                                            False, False, False, True]


def test_frame_sizes_match_the_listing():
    one_degree = build_telegram(encode_fan(np.zeros(180)), DEVICE_TO_HOST)
    half_degree = build_telegram(encode_fan(np.zeros(361)), DEVICE_TO_HOST)
    assert len(one_degree) == 370 and one_degree[2:4] == b"\x6C\x01"
    assert len(half_degree) == 732 and half_degree[2:4] == b"\xD6\x02"


@pytest.mark.parametrize("payload, complaint", [
    (b"\xA0\x00\x10", "not a measured-value"),
    (b"\xB0\x02\x40\x01\x00\x02\x00\x10", "cm"),  # unit bits 01 = mm
    (b"\xB0\x02\x20\x01\x00\x02\x00\x10", "partial"),
    (b"\xB0\x03\x00\x01\x00\x02\x00\x10", "announced"),
])
def test_malformed_fans_are_refused(payload, complaint):
    with pytest.raises(MeasurementFormatError, match=complaint):
        decode_fan(payload)


def test_beam_angles():
    assert beam_angles(180)[[0, 89, 179]].tolist() == [0.5, 89.5, 179.5]
    assert beam_angles(181)[[0, 90, 180]].tolist() == [0.0, 90.0, 180.0]
    assert beam_angles(361)[[0, 1, 360]].tolist() == [0.0, 0.5, 180.0]
    with pytest.raises(MeasurementFormatError):
        beam_angles(360)
