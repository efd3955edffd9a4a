"""A plan request refused from its first bytes (binpick.serve.admission): only an image header that
certainly claims more pixels than any sensor; everything else is left to the service's checks."""

import base64
import json
import struct

from binpick.serve.admission import PREFIX_BYTES, oversized_image


def _png(width: int, height: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr + b"\0" * 4 + b"\0" * 200


def _npy(rows: int, cols: int) -> bytes:
    header = f"{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}), }}".encode()
    header += b" " * (63 - (10 + len(header)) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"\0" * 200


def _body(depth: bytes, fmt: str = "png", separators=(", ", ": "), **extra) -> bytes:
    request = {"intrinsics": {"fx": 600.0}, "depth": {"format": fmt, "data": base64.b64encode(depth).decode()}}
    return json.dumps({**request, **extra}, separators=separators).encode()


def test_a_png_or_npy_header_claiming_a_huge_image_is_named_from_the_first_bytes():
    assert "20000x20000 pixels" in oversized_image(_body(_png(20000, 20000)))
    assert "15000x15000 pixels" in oversized_image(_body(_npy(15000, 15000), "npy", separators=(",", ":")))
    colour = base64.b64encode(_png(30000, 20000)).decode()
    assert "30000x20000" in oversized_image(_body(_png(640, 480), color={"format": "png", "data": colour}))


def test_sensor_sized_images_escaped_text_or_a_header_beyond_the_prefix_pass_to_the_service():
    assert oversized_image(_body(_png(640, 480))) is None
    assert oversized_image(_body(_npy(1544, 2064), "npy")) is None
    data = base64.b64encode(_png(20000, 20000))
    escaped = b'{"depth": {"format": "png", "data": "' + data[:12] + b"\\/" + data[12:] + b'"}}'  # JSON may escape "/"
    assert oversized_image(escaped) is None  # left to the service, which decodes the parsed string
    late = json.dumps({"pad": "x" * PREFIX_BYTES}).encode()[:-1] + b", " + _body(_png(20000, 20000))[1:]
    assert oversized_image(late) is None
    assert oversized_image(b"") is None and oversized_image(b'{"data": "not base64 at all!"}') is None


def test_an_uploads_raw_file_part_claiming_a_huge_image_is_named_too():
    from binpick.serve.client import _multipart

    body = b"".join(_multipart({"request": "{}"}, {"depth": _png(20000, 20000)})[0])
    assert "20000x20000 pixels" in oversized_image(body)
    assert oversized_image(b"".join(_multipart({"request": "{}"}, {"depth": _png(640, 480)})[0])) is None
    assert "15000x15000" in oversized_image(b"".join(_multipart({}, {"depth": _npy(15000, 15000)})[0]))
