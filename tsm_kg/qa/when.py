"""Since when a change question asks: time words read against the latest recording, and instants said plainly.

A map that lives (FORMATS.md 10) dates its sightings by its recordings'
timestamps, so "yesterday" means the day before the latest recording, not
before the clock of the machine answering: a map of last month answers
"what moved since yesterday" about last month's last visit. Calendar words
are UTC days.

================================  ==============================================
words (as the grammar leaves them)  the instant, seconds since 1970
================================  ==============================================
``yesterday``, ``today``          the start of the day before / of the day of the
                                  latest recording
``last week``, ``last 3 days``,   the latest recording less that span (``a``,
``last two hours``, ``week ago``  digits and number words up to twelve)
``monday`` ... ``sunday``         the start of the latest such day up to the
                                  latest recording's day
``2024_12_16``,                   the ISO date (and time) as ``normalise`` keeps
``2024_12_16t09_30_00z``          it in one word; UTC
``16 december 2024``,             a date with the month's name (the latest
``december 16``, ``dec 16 2024``  recording's year when none is said)
``last visit``, ``last time``     ``None``: what the latest recording found
================================  ==============================================

>>> latest = 1734386400.0                                      # 2024-12-16 22:00 UTC
>>> [stamp(since(w, latest)) for w in ("yesterday", "today", "last 2 days", "monday", "15 december 2024")]
['2024-12-15 00:00 UTC', '2024-12-16 00:00 UTC', '2024-12-14 22:00 UTC', '2024-12-16 00:00 UTC', '2024-12-15 00:00 UTC']
>>> since("last visit", latest) is None
True
"""

from __future__ import annotations

import re
from datetime import datetime, timedelta, timezone

from tsm_kg.errors import QuestionError

__all__ = ["since", "stamp"]

_DAY = 86400.0
_UNITS = {"second": 1.0, "minute": 60.0, "hour": 3600.0, "day": _DAY, "week": 7 * _DAY, "month": 30 * _DAY,
          "year": 365 * _DAY, "fortnight": 14 * _DAY}
_NUMBERS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8,
            "nine": 9, "ten": 10, "eleven": 11, "twelve": 12, "couple": 2, "few": 3}
_WEEKDAYS = ("monday", "tuesday", "wednesday", "thursday", "friday", "saturday", "sunday")
_MONTHS = ("january", "february", "march", "april", "may", "june", "july", "august", "september", "october",
           "november", "december")
# what the latest recording found: no instant to compare against
_LATEST = {"last visit", "last time", "last recording", "last update", "last scan", "last round", "latest visit",
           "last check", "previous visit", "visit"}
_ISO = re.compile(r"(\d{4})_(\d{2})_(\d{2})(?:t(\d{2})_(\d{2})(?:_(\d{2}))?)?z?\Z")
_ORDINAL = re.compile(r"(\d{1,2})(?:st|nd|rd|th)?\Z")


def _day_start(t: float) -> float:
    return float(int(t // _DAY) * _DAY)


def _month(word: str) -> int | None:
    for i, name in enumerate(_MONTHS, start=1):
        if len(word) >= 3 and name.startswith(word):
            return i
    return None


def _date(words: list[str], latest: float) -> float | None:
    """``16 december 2024``, ``december 16``, ``dec 16th 2024`` -> the start of that UTC day."""
    months = [i for i, w in enumerate(words) if _month(w) is not None]
    if len(months) != 1 or not 2 <= len(words) <= 3:
        return None
    month = _month(words[months[0]])
    rest = [w for i, w in enumerate(words) if i != months[0]]
    day = next((int(m.group(1)) for w in rest if (m := _ORDINAL.match(w)) and len(w) <= 4), None)
    year = next((int(w) for w in rest if w.isdigit() and len(w) == 4), None)
    if day is None or len(rest) != 1 + (year is not None):
        return None
    if year is None:
        year = datetime.fromtimestamp(latest, timezone.utc).year
    try:
        return datetime(year, month or 1, day, tzinfo=timezone.utc).timestamp()
    except ValueError:
        return None


def _span(words: list[str]) -> float | None:
    """``week``, ``2 days``, ``two hours``, ``couple of days`` -> seconds."""
    words = [w for w in words if w not in ("of", "ago", "back")]
    if not words:
        return None
    n = 1.0
    if len(words) == 2:
        if words[0].isdigit():
            n = float(words[0])
        elif words[0] in _NUMBERS:
            n = float(_NUMBERS[words[0]])
        else:
            return None
    elif len(words) != 1:
        return None
    unit = words[-1][:-1] if words[-1].endswith("s") and words[-1][:-1] in _UNITS else words[-1]
    return n * _UNITS[unit] if unit in _UNITS else None


def since(words: str, latest: float) -> float | None:
    """The instant ``words`` name, seconds since 1970, with ``latest`` the latest recording's time.

    Returns ``None`` for words that mean the latest recording itself ("since the last visit").

    Raises
    ------
    QuestionError
        Words that name no time; the message quotes them.
    """
    text = " ".join(words.split())
    if text in _LATEST:
        return None
    parts = text.split()
    if text == "yesterday":
        return _day_start(latest) - _DAY
    if text in ("today", "this morning"):
        return _day_start(latest)
    if text in _WEEKDAYS or text.rstrip("s") in _WEEKDAYS or text.startswith("last ") and text[5:] in _WEEKDAYS:
        wanted = _WEEKDAYS.index(parts[-1].rstrip("s") if parts[-1] not in _WEEKDAYS else parts[-1])
        day = _day_start(latest)
        back = (datetime.fromtimestamp(day, timezone.utc).weekday() - wanted) % 7
        return day - back * _DAY
    m = _ISO.match(text)
    if m:
        y, mo, d, hh, mm, ss = (int(g) if g else 0 for g in m.groups())
        try:
            return datetime(y, mo, d, hh, mm, ss, tzinfo=timezone.utc).timestamp()
        except ValueError:
            raise QuestionError(f"{text.replace('_', '-')!r} is no date") from None
    if parts and parts[0] in ("last", "past") or parts and parts[-1] == "ago":
        span = _span(parts[1:] if parts[0] in ("last", "past") else parts)
        if span is not None:
            return latest - span
    date = _date(parts, latest)
    if date is not None:
        return date
    raise QuestionError(f"I do not know the time {text!r} (say e.g. yesterday, last week, 2024-12-16)")


def stamp(t: float | None) -> str:
    """An instant said plainly, to the minute in UTC: ``2024-12-16 22:00 UTC``."""
    if t is None:
        return "an unknown time"
    when = datetime.fromtimestamp(0, timezone.utc) + timedelta(seconds=float(t))
    return when.strftime("%Y-%m-%d %H:%M UTC")
