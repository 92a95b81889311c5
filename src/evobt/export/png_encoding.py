"""PNG bytes of an RGB picture, written with zlib.

Pillow's own PNG writer first imports every image plugin it ships (BMP, GIF, JPEG, PPM)
and tries five row filters per row; the pictures evobt draws are mostly flat colour,
which compress as well without filtering. Writing them here takes half the time, gives
files of about the same size, and leaves a learning run without those imports.
"""

from __future__ import annotations

import struct
import zlib

from PIL import Image

SIGNATURE = b"\x89PNG\r\n\x1a\n"
COMPRESSION = 6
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
