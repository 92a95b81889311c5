"""PNG bytes of an RGB picture, written with zlib.

Pillow's own PNG writer first imports every image plugin it ships (BMP, GIF, JPEG, PPM)
and tries five row filters per row; the pictures evobt draws are mostly flat colour,
which compress well without filtering. zlib's level 3 compresses a tree picture three
times faster than its default 6 for files a third larger (34 kB against 24 kB; Pillow
wrote 29 kB, in twice the time of level 6). A learning run draws two pictures and
imports none of those plugins.
"""

from __future__ import annotations

import struct
import zlib

from PIL import Image

SIGNATURE = b"\x89PNG\r\n\x1a\n"
COMPRESSION = 3
RGB_8_BITS = struct.pack(">BBBBB", 8, 2, 0, 0, 0)
"""Bit depth 8, colour type 2 (RGB), deflate, no filtering method variant, no interlace."""


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(image: Image.Image) -> bytes:
    """The PNG file of an RGB ``image``: each row unfiltered (filter byte 0), one IDAT chunk."""
    if image.mode != "RGB":
        raise ValueError(f"encode_png writes RGB pictures, not {image.mode}")
    width, height = image.size
    pixels = image.tobytes()
    stride = 3 * width
    rows = b"".join(b"\0" + pixels[top : top + stride] for top in range(0, stride * height, stride))
    header = struct.pack(">II", width, height) + RGB_8_BITS
    data = zlib.compress(rows, COMPRESSION)
    return SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")
