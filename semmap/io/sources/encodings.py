"""The pixel encodings of ``sensor_msgs/Image`` that cameras publish, decoded to RGB.

:func:`decode_raw` turns the data of one ``sensor_msgs/Image`` into an
``(H, W, 3)`` uint8 RGB array. Supported, with the names of ROS's
``sensor_msgs/image_encodings.hpp`` (case-insensitive):

* 8-bit colour and grey: ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, ``mono8`` and the
  OpenCV names ``8UC1``, ``8UC3`` (BGR, as cv_bridge), ``8UC4``;
* 16-bit colour and grey: ``rgb16``, ``bgr16``, ``rgba16``, ``bgra16``, ``mono16``
  (the high byte of each value, in the message's byte order);
* YUV 4:2:2: ``yuv422`` / ``uyvy`` (U Y V Y) and ``yuv422_yuy2`` / ``yuyv`` (Y U Y V),
  and YUV 4:2:0: ``nv12``, ``nv21``, converted with the BT.601 full-range equations
  (as OpenCV and cv_bridge do);
* Bayer mosaics ``bayer_rggb8``, ``bayer_bggr8``, ``bayer_gbrg8``, ``bayer_grbg8``
  (and their 16-bit forms): each 2x2 cell gives the colour of its four pixels (a
  coarse demosaicing; the recognizer scales images down far more than that).

Depth and other measurement images (``16UC1``, ``32FC1``, ...) are not pictures of
objects and are refused.
"""
from __future__ import annotations

import numpy as np

from ...exceptions import InputError

__all__ = ["SUPPORTED_ENCODINGS", "CorruptImage", "decode_raw"]


class CorruptImage(Exception):
    """The data of an image message do not hold the image its header describes (the
    source skips and counts that image).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> short = SimpleNamespace(encoding="rgb8", width=2, height=2, step=6, data=np.zeros(5, np.uint8))
    >>> try:
    ...     decode_raw(short, "/camera/image_raw")
    ... except CorruptImage as error:
    ...     print(error)
    5 bytes for 2x2 rgb8 with step 6
    """


_EIGHT_BIT = {
    # encoding: (channels, channel order to get RGB)
    "rgb8": (3, [0, 1, 2]),
    "bgr8": (3, [2, 1, 0]),
    "8uc3": (3, [2, 1, 0]),  # OpenCV convention (cv_bridge)
    "rgba8": (4, [0, 1, 2]),
    "bgra8": (4, [2, 1, 0]),
    "8uc4": (4, [2, 1, 0]),
    "mono8": (1, [0, 0, 0]),
    "8uc1": (1, [0, 0, 0]),
}
_SIXTEEN_BIT = {
    "rgb16": (3, [0, 1, 2]),
    "bgr16": (3, [2, 1, 0]),
    "rgba16": (4, [0, 1, 2]),
    "bgra16": (4, [2, 1, 0]),
    "mono16": (1, [0, 0, 0]),
}
# bytes per two pixels: (index of Y0, U, Y1, V)
_YUV422 = {"yuv422": (1, 0, 3, 2), "uyvy": (1, 0, 3, 2), "yuv422_yuy2": (0, 1, 2, 3), "yuyv": (0, 1, 2, 3)}
_YUV420 = {"nv12": (0, 1), "nv21": (1, 0)}  # order of U and V in the chroma plane
_BAYER = {"rggb": ((0, 0), (0, 1), (1, 0), (1, 1)), "bggr": ((1, 1), (0, 1), (1, 0), (0, 0)),
          "gbrg": ((1, 0), (0, 0), (1, 1), (0, 1)), "grbg": ((0, 1), (0, 0), (1, 1), (1, 0))}
# per pattern: the cell positions (row, column) of R, G, G, B

#: Every encoding :func:`decode_raw` reads, as ROS names them.
SUPPORTED_ENCODINGS = (
    "rgb8", "bgr8", "rgba8", "bgra8", "mono8", "8UC1", "8UC3", "8UC4",
    "rgb16", "bgr16", "rgba16", "bgra16", "mono16",
    "yuv422", "uyvy", "yuv422_yuy2", "yuyv", "nv12", "nv21",
    *(f"bayer_{p}{bits}" for bits in (8, 16) for p in _BAYER),
)


def _rows(msg, bytes_per_row: int, height: int) -> np.ndarray:
    step = int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if step < bytes_per_row or data.size < height * step:
        raise CorruptImage(f"{data.size} bytes for {int(msg.width)}x{height} {msg.encoding} with step {step}")
    return data[: height * step].reshape(height, step)[:, :bytes_per_row]


def _high_bytes(rows: np.ndarray, bigendian: bool) -> np.ndarray:
    """16-bit values (two bytes each) -> their high byte."""
    return np.ascontiguousarray(rows[:, 0::2] if bigendian else rows[:, 1::2])


def _yuv_to_rgb(y, u, v) -> np.ndarray:
    y, u, v = (np.asarray(a, dtype=np.float64) for a in (y, u, v))
    u, v = u - 128.0, v - 128.0
    rgb = np.stack([y + 1.402 * v, y - 0.344136 * u - 0.714136 * v, y + 1.772 * u], axis=-1)
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def decode_raw(msg, topic: str) -> np.ndarray:
    """The ``(H, W, 3)`` uint8 RGB pixels of a ``sensor_msgs/Image`` message.

    Raises
    ------
    InputError
        The encoding is not one of :data:`SUPPORTED_ENCODINGS` (the message names
        the topic).
    CorruptImage
        The data are shorter than the size and row step say.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> uyvy = SimpleNamespace(encoding="yuv422", width=2, height=1, step=4, is_bigendian=0,
    ...                        data=np.array([128, 76, 128, 76], np.uint8))   # two grey pixels
    >>> decode_raw(uyvy, "/camera/image_raw").tolist()
    [[[76, 76, 76], [76, 76, 76]]]
    """
    encoding = str(msg.encoding).lower()
    height, width = int(msg.height), int(msg.width)
    if encoding not in {e.lower() for e in SUPPORTED_ENCODINGS}:
        raise InputError(f"topic {topic}: image encoding {msg.encoding!r} is not supported "
                         f"(supported: {', '.join(SUPPORTED_ENCODINGS)})")
    if height <= 0 or width <= 0:
        raise CorruptImage(f"size {width}x{height}")
    bigendian = bool(getattr(msg, "is_bigendian", 0))
    if encoding in _EIGHT_BIT:
        channels, order = _EIGHT_BIT[encoding]
        pixels = _rows(msg, width * channels, height).reshape(height, width, channels)
        return np.ascontiguousarray(pixels[:, :, order])
    if encoding in _SIXTEEN_BIT:
        channels, order = _SIXTEEN_BIT[encoding]
        pixels = _high_bytes(_rows(msg, 2 * width * channels, height), bigendian).reshape(height, width, channels)
        return np.ascontiguousarray(pixels[:, :, order])
    if encoding in _YUV422:
        if width % 2:
            raise CorruptImage(f"{msg.encoding} needs an even width, got {width}")
        i_y0, i_u, i_y1, i_v = _YUV422[encoding]
        quads = _rows(msg, 2 * width, height).reshape(height, width // 2, 4)
        y = np.empty((height, width), dtype=np.uint8)
        y[:, 0::2], y[:, 1::2] = quads[:, :, i_y0], quads[:, :, i_y1]
        return _yuv_to_rgb(y, np.repeat(quads[:, :, i_u], 2, axis=1), np.repeat(quads[:, :, i_v], 2, axis=1))
    if encoding in _YUV420:
        if width % 2 or height % 2:
            raise CorruptImage(f"{msg.encoding} needs an even width and height, got {width}x{height}")
        i_u, i_v = _YUV420[encoding]
        rows = _rows(msg, width, height + height // 2)
        y, chroma = rows[:height], rows[height:].reshape(height // 2, width // 2, 2)
        u = np.repeat(np.repeat(chroma[:, :, i_u], 2, axis=0), 2, axis=1)
        v = np.repeat(np.repeat(chroma[:, :, i_v], 2, axis=0), 2, axis=1)
        return _yuv_to_rgb(y, u, v)
    pattern, bits = encoding[len("bayer_"):-1 if encoding.endswith("8") else -2], 8 if encoding.endswith("8") else 16
    if width % 2 or height % 2:
        raise CorruptImage(f"{msg.encoding} needs an even width and height, got {width}x{height}")
    rows = _rows(msg, width * bits // 8, height)
    mosaic = _high_bytes(rows, bigendian) if bits == 16 else rows
    cells = mosaic.reshape(height // 2, 2, width // 2, 2)
    (rr, rc), (g1r, g1c), (g2r, g2c), (br, bc) = _BAYER[pattern]
    green = (cells[:, g1r, :, g1c].astype(np.uint16) + cells[:, g2r, :, g2c] + 1) // 2
    rgb = np.stack([cells[:, rr, :, rc], green.astype(np.uint8), cells[:, br, :, bc]], axis=-1)
    return np.ascontiguousarray(np.repeat(np.repeat(rgb, 2, axis=0), 2, axis=1))
