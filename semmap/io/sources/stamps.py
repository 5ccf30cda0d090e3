"""Time stamps: integer nanoseconds from the input to the outputs, and times a person can read.

A ROS header stamp is two integers (seconds and nanoseconds); a float64 of the
seconds since 1970 keeps only about a quarter of a microsecond, so semmap carries
every stamp of a bag as an integer number of nanoseconds (:attr:`Frame.stamp_ns
<semmap.io.sources.Frame.stamp_ns>`) and writes it unchanged into its MCAP files,
ROS 2 bags and vector tables. Times shown to people are ISO 8601 UTC with every
digit of the stamp, and the seconds since the recording's start; stamps before the
year 2000 are a clock that counts from 0 (simulated time, ``use_sim_time``) and are
shown as seconds.
"""
from __future__ import annotations

import datetime
import math
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

__all__ = ["EPOCH_FROM_NS", "seconds_to_ns", "ns_to_text", "text_to_ns", "format_stamp", "is_epoch",
           "TimeBase"]

NS_PER_SECOND = 1_000_000_000
#: Stamps from 2000-01-01T00:00:00Z on are wall-clock (epoch) time; earlier ones count
#: from 0: simulated time.
EPOCH_FROM_NS = 946_684_800 * NS_PER_SECOND


def seconds_to_ns(seconds: float) -> int:
    """A time in seconds as integer nanoseconds (the nearest; the whole seconds are
    split off first, so that 1.7e9 s keeps its sub-microsecond digits).

    Examples
    --------
    >>> seconds_to_ns(1700000000.25), seconds_to_ns(0.1)
    (1700000000250000000, 100000000)
    """
    whole = math.floor(seconds)
    return int(whole) * NS_PER_SECOND + int(round((seconds - whole) * 1e9))


def ns_to_text(ns: int) -> str:
    """Nanoseconds as exact decimal seconds (no trailing zeros), the text
    :func:`text_to_ns` reads back to the same integer.

    Examples
    --------
    >>> ns_to_text(1700000000123456789), ns_to_text(1_500_000_000), ns_to_text(-50_000_000)
    ('1700000000.123456789', '1.5', '-0.05')
    """
    sign = "-" if ns < 0 else ""
    whole, fraction = divmod(abs(int(ns)), NS_PER_SECOND)
    if not fraction:
        return f"{sign}{whole}.0"
    return f"{sign}{whole}.{fraction:09d}".rstrip("0")


def text_to_ns(text: str) -> int | None:
    """Decimal seconds written as text, as exact integer nanoseconds (rounded to the
    nearest); None when the text is not a finite decimal number.

    Examples
    --------
    >>> text_to_ns("1700000000.123456789"), text_to_ns("0.1"), text_to_ns("1e3"), text_to_ns("x")
    (1700000000123456789, 100000000, 1000000000000, None)
    """
    try:
        value = Decimal(text.strip())
    except InvalidOperation:
        return None
    if not value.is_finite():
        return None
    return int((value * NS_PER_SECOND).to_integral_value())


def is_epoch(ns: int) -> bool:
    """Whether a stamp is wall-clock time (from the year 2000 on) rather than a
    clock counting from 0 (simulated time).

    Examples
    --------
    >>> is_epoch(1_700_000_000 * 10 ** 9), is_epoch(12 * 10 ** 9)
    (True, False)
    """
    return int(ns) >= EPOCH_FROM_NS


def _seconds_text(ns: int) -> str:
    text = ns_to_text(ns)
    return text[:-2] if text.endswith(".0") else text


def format_stamp(ns: int, start_ns: int | None = None) -> str:
    """A stamp for people: ISO 8601 UTC with every digit (and, given the recording's
    first stamp ``start_ns``, the seconds since then), or seconds for a clock that
    counts from 0 (simulated time).

    Examples
    --------
    >>> format_stamp(1700000000123456789)
    '2023-11-14T22:13:20.123456789Z'
    >>> format_stamp(1700000012500000000, start_ns=1700000000000000000)
    '2023-11-14T22:13:32.5Z (+12.5 s)'
    >>> format_stamp(49_999_952)
    '0.049999952 s'
    """
    ns = int(ns)
    if not is_epoch(ns):
        return f"{_seconds_text(ns)} s"
    whole, fraction = divmod(ns, NS_PER_SECOND)
    day = datetime.datetime.fromtimestamp(whole, tz=datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    text = day + (f".{fraction:09d}".rstrip("0") if fraction else "") + "Z"
    if start_ns is not None and is_epoch(start_ns):
        since = ns - int(start_ns)
        text += f" ({'+' if since >= 0 else '-'}{_seconds_text(abs(since))} s)"
    return text


def _plain(t) -> str:
    value = float(t)
    return str(int(value)) if value.is_integer() and abs(value) < 1e16 else repr(value)


@dataclass(frozen=True)
class TimeBase:
    """How the times of one input are counted and shown.

    ``per_second`` units make a second: ``10**9`` for a bag's integer nanoseconds
    (shown by :func:`format_stamp`, against the recording's first stamp ``start``),
    1 for the numbers of a table's timestamp column (shown with all their digits).

    Examples
    --------
    >>> bag = TimeBase(per_second=10 ** 9, start=1_700_000_000 * 10 ** 9)
    >>> bag.show(1_700_000_004 * 10 ** 9), bag.span(2_600_000_000)
    ('2023-11-14T22:13:24Z (+4 s)', '2.6 s')
    >>> TimeBase().show(1700000010.5), TimeBase().span(2.5)
    ('1700000010.5', '2.5')
    """

    per_second: int = 1
    start: int | float | None = None

    @property
    def nanoseconds(self) -> bool:
        return self.per_second == NS_PER_SECOND

    def show(self, t) -> str:
        """One time, for people."""
        if self.nanoseconds:
            return format_stamp(int(t), None if self.start is None else int(self.start))
        return _plain(t)

    def span(self, dt) -> str:
        """A length of time, for people (seconds for a bag)."""
        if self.nanoseconds:
            return f"{_seconds_text(int(dt))} s"
        return _plain(dt)

    def units(self, seconds: float):
        """A number of seconds (or table units) in this base's units."""
        return seconds * self.per_second if self.nanoseconds else seconds
