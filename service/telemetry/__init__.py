"""Telemetry readers (docs/architecture.md §4, §6): recorded logs to time-stamped SI samples.

:func:`read_log` recognises the format by the file's content (the extension only breaks a tie) and returns
a :class:`~service.telemetry._common.TelemetryLog`. The readers are pure parsing: the file is read once, at
the open. Formats:

- MAVLink telemetry logs ``.tlog`` (MAVLink 1 and 2, ardupilotmega dialect; pymavlink, extra ``service``),
  :mod:`service.telemetry.tlog`;
- ArduPilot dataflash logs, binary ``.bin`` and text ``.log``, :mod:`service.telemetry.dataflash`;
- PX4 ULog ``.ulg`` (pyulog, extra ``replay``), :mod:`service.telemetry.ulog`.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from service.errors import TelemetryError
from service.telemetry._common import Counters, Stream, TelemetryLog, check_plausible

__all__ = ["Counters", "Stream", "TelemetryError", "TelemetryLog", "detect_format", "read_log"]

#: The largest log read [bytes]: the readers hold the whole file and its decoded records in memory.
MAX_LOG_BYTES = 2 * 1024**3
EXPECTED = ("expected a MAVLink telemetry log (.tlog), an ArduPilot dataflash log (.bin binary or .log text) "
            "or a PX4 ULog (.ulg)")


def _looks_like_tlog(data: bytes) -> bool:
    """Two consecutive tlog records at the start: time stamp, magic byte, and the next record's magic."""
    pos = 0
    for _ in range(2):
        if len(data) < pos + 11 or data[pos + 8] not in (0xFE, 0xFD):
            return False
        plen = data[pos + 9]
        pos += 8 + (6 + plen + 2 if data[pos + 8] == 0xFE else 10 + plen + 2 + (13 if data[pos + 10] & 1 else 0))
        if pos >= len(data):
            return True
    return True


def detect_format(data: bytes, suffix: str = "") -> str | None:
    """``"ulog"``, ``"dataflash-bin"``, ``"dataflash-text"``, ``"tlog"`` or None, from the content."""
    from service.telemetry.ulog import MAGIC

    if data.startswith(MAGIC):
        return "ulog"
    head = data[:65536]
    if head.startswith(b"\xa3\x95\x80") or (suffix == ".bin" and b"\xa3\x95\x80" in head[:4096]):
        return "dataflash-bin"
    if b"FMT," in head and sum(32 <= b < 127 or b in (9, 10, 13) for b in head[:4096]) > 0.95 * min(len(head), 4096):
        return "dataflash-text"
    if _looks_like_tlog(data) or (suffix == ".tlog" and (b"\xfe" in head or b"\xfd" in head)):
        return "tlog"
    return None


#: What a path that is not a regular file is, by its ``stat`` type.
NOT_A_FILE = ((stat.S_ISDIR, "is a directory"), (stat.S_ISFIFO, "is a FIFO (named pipe), not a regular file"),
              (stat.S_ISCHR, "is a character device, not a regular file"),
              (stat.S_ISBLK, "is a block device, not a regular file"),
              (stat.S_ISSOCK, "is a socket, not a regular file"))


def read_file(path: Path) -> bytes:
    """The content of the regular file ``path``; anything else is refused with a :class:`TelemetryError` that
    says what it is (missing, a directory, a FIFO, a device, a socket, unreadable). The file is opened
    without blocking and checked before it is read, so a FIFO without a writer never hangs the reader."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise TelemetryError(f"{path}: no such file; {EXPECTED}") from None
    except NotADirectoryError:
        raise TelemetryError(f"{path}: no such file (a part of the path is not a directory); {EXPECTED}") from None
    except IsADirectoryError:
        raise TelemetryError(f"{path}: is a directory; {EXPECTED}") from None
    except PermissionError:
        raise TelemetryError(f"{path}: permission denied (the file cannot be read); {EXPECTED}") from None
    except OSError as exc:
        raise TelemetryError(f"{path}: cannot be opened ({exc.strerror or exc}); {EXPECTED}") from None
    try:
        mode = os.fstat(fd).st_mode
        for test, what in NOT_A_FILE:
            if test(mode):
                raise TelemetryError(f"{path}: {what}; {EXPECTED}")
        if not stat.S_ISREG(mode):
            raise TelemetryError(f"{path}: not a regular file; {EXPECTED}")
        size = os.fstat(fd).st_size
        if size > MAX_LOG_BYTES:
            raise TelemetryError(f"{path}: {size} bytes, larger than the {MAX_LOG_BYTES} bytes (2 GiB) a log may "
                                 "have; split the log")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read()
    except OSError as exc:
        raise TelemetryError(f"{path}: cannot be read ({exc.strerror or exc}); {EXPECTED}") from None
    finally:
        os.close(fd)


def read_log(path, *, system_id: int | None = None) -> TelemetryLog:
    """Read a recorded telemetry log into SI samples (format by content; see the module docstring).

    Parameters
    ----------
    path : str or Path
    system_id : int, optional
        MAVLink system id of the vehicle in a ``.tlog`` (default: the most frequent vehicle HEARTBEAT).

    Raises
    ------
    TelemetryError
        The path is missing or not a regular file (:func:`read_file`), larger than :data:`MAX_LOG_BYTES`,
        too large for the memory left (a MemoryError while reading, as one line), the file is empty, of an unknown
        format, or damaged before any usable record. A file that is damaged further on is read up to and
        around the damage, which ``log.counters`` counts.
    """
    try:
        return _read_log(Path(path), system_id)
    except MemoryError:
        raise TelemetryError(f"{path}: not enough memory to read the log (the readers hold the file and its "
                             "records in memory); free memory or split the log") from None


def _read_log(p: Path, system_id: int | None) -> TelemetryLog:
    path = p
    data = read_file(p)
    if not data:
        raise TelemetryError(f"{path}: the file is empty; {EXPECTED}")
    fmt = detect_format(data, p.suffix.lower())
    if fmt is None:
        raise TelemetryError(f"{path}: not a telemetry log (first bytes {data[:8].hex(' ')}); {EXPECTED}")
    if system_id is not None and fmt != "tlog":
        raise TelemetryError(f"system_id: {system_id} applies to MAVLink telemetry logs only; {path} is {fmt}")
    if fmt == "ulog":
        from service.telemetry.ulog import read_ulog

        log = read_ulog(p, data)
    elif fmt.startswith("dataflash"):
        from service.telemetry.dataflash import read_dataflash

        log = read_dataflash(p, data, text=fmt == "dataflash-text")
    else:
        from service.telemetry.tlog import read_tlog

        log = read_tlog(p, data, system_id=system_id)
    check_plausible(log)  # every reader's streams: one plausibility rule
    return log
