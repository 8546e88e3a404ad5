"""LZF decompression (the format PCL uses for ``DATA binary_compressed``).

An LZF stream is a sequence of chunks, each starting with a control byte:

* ``ctrl < 32``: a literal run of ``ctrl + 1`` bytes follows.
* otherwise a back-reference: length ``ctrl >> 5`` (7 means "add the next
  byte"), plus 2; distance ``((ctrl & 31) << 8) + next byte + 1`` back from
  the end of the output produced so far. A reference may overlap the bytes it
  produces (distance < length), which repeats the last ``distance`` bytes.
"""


def decompress(data, expected_size):
    """Decompress LZF ``data`` that must expand to exactly ``expected_size`` bytes.

    Raises ValueError (with the input offset) on a corrupt stream.
    """
    src = bytes(data)
    out = bytearray()
    pos, end = 0, len(src)
    while pos < end:
        ctrl = src[pos]
        pos += 1
        if ctrl < 32:
            run = ctrl + 1
            if pos + run > end:
                raise ValueError(f"literal run past the end of the data at byte {pos - 1}")
            out += src[pos:pos + run]
            pos += run
            continue
        length = ctrl >> 5
        if length == 7:
            if pos >= end:
                raise ValueError(f"back-reference cut off at byte {pos - 1}")
            length += src[pos]
            pos += 1
        if pos >= end:
            raise ValueError(f"back-reference cut off at byte {pos - 1}")
        distance = ((ctrl & 31) << 8) + src[pos] + 1
        pos += 1
        length += 2
        start = len(out) - distance
        if start < 0:
            raise ValueError(f"back-reference before the start of the output at byte {pos - 2}")
        if distance >= length:
            out += out[start:start + length]
        else:
            # Overlapping copy: the result repeats the last `distance` bytes.
            period = out[start:]
            out += (period * (length // distance + 1))[:length]
    if len(out) != expected_size:
        raise ValueError(f"data expands to {len(out)} bytes, expected {expected_size}")
    return bytes(out)
