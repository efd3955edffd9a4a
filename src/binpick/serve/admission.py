"""A plan request refused from its first bytes: an image whose header claims more pixels than any sensor.

A decompression bomb is a small body (1 MB of JSON) whose base64 PNG or ``.npy`` claims a huge
image.  :class:`~binpick.serve.service.PlanningService` refuses it from the header before decoding;
this module does so before the JSON is even parsed, from the body's first bytes as they arrive, so
that a bomb costs the server little more than reading it (parsing 1 MB of JSON is work every other
request on the event loop waits behind).  Only what is certain is refused: an image object's
``"data"`` string whose first base64 characters decode to a PNG or ``.npy`` header naming more than
:data:`binpick.frame.MAX_PIXELS` pixels, or such a header as raw bytes (an upload's file part).
Anything else (escaped characters, a header beyond the prefix) is left to the service's checks.
"""

from __future__ import annotations

import base64
import binascii
import re

from ..frame import MAX_PIXELS, image_header_shape

__all__ = ["PREFIX_BYTES", "oversized_image"]

PREFIX_BYTES = 65536
"""How much of a body is looked at [bytes] (the images' headers come first in their strings)."""
_DATA = re.compile(rb'"data"\s*:\s*"([A-Za-z0-9+/=]{64,4096})')
"""An image's base64 text, its first 64 to 4,096 characters (3 KB decoded: a header)."""


_RAW = re.compile(rb"\x89PNG\r\n\x1a\n|\x93NUMPY")
"""The signatures of a PNG and a ``.npy`` file, where an upload's file part begins."""


def oversized_image(prefix: bytes) -> str | None:
    """One line naming an image of ``prefix`` (a body's first bytes) whose header claims more than
    :data:`~binpick.frame.MAX_PIXELS` pixels, or None."""
    prefix = prefix[:PREFIX_BYTES]
    for match in _RAW.finditer(prefix):
        if (found := _too_many_pixels(prefix[match.start() : match.start() + 4096])) is not None:
            return found
    for match in _DATA.finditer(prefix):
        text = match.group(1)
        try:
            header = base64.b64decode(text[: len(text) - len(text) % 4], validate=True)
        except (binascii.Error, ValueError):
            continue
        if (found := _too_many_pixels(header)) is not None:
            return found
    return None


def _too_many_pixels(header: bytes) -> str | None:
    """The refusal for a file's first bytes whose header claims more than MAX_PIXELS pixels, or None."""
    shape = image_header_shape(header, "npy")  # a PNG's or a JPEG's header is read by its signature
    if shape is not None and shape[0] * shape[1] > MAX_PIXELS:
        return f"an image of {shape[1]}x{shape[0]} pixels is more than any depth sensor gives ({MAX_PIXELS} at most)"
    return None
