"""A damaged ULog definition costs only the topics that use it (issue 17, class 3: damaged real logs).

The definitions section of a real PX4 log (``sample.ulg`` in the ``shared/flightlogs`` folder next to the
repository; skipped, naming the path, where absent) is damaged one byte at a time: in every format message
(``F``: its name, field types and names, separators, array sizes, length and type bytes), in every
subscription message (``A``), in info and parameter messages, and at seeded random bytes across the whole
section. The messages are found by parsing the file here, independently of the reader. Each damaged copy is
read by ``read_log`` next to the intact file: it must never raise; every topic that does not use the damaged
definition (nor a format nested in it) reads exactly as from the intact file (times and values); a topic
that uses it reads as from the intact file or is lost, and then its data messages are counted ``bad_format``
and the topic is named in the log notes; nothing else is counted lost.

The systematic cases read the log's first ``PREFIX`` bytes (the whole definitions section and the first
24 KB of its data, every topic the reader uses among them: a log cut short, which the reader reads up to the
cut), so that some thousand damaged copies are read in seconds; the cases of the issue are read whole.
"""

from __future__ import annotations

import random
import re
import struct
from collections import Counter

import numpy as np
import pytest

from tests.test_telemetry_damage import _qsam, _real

#: Bytes of the log read by the systematic cases (cut at the message boundary before it).
PREFIX = 60_000
#: Seeded random single-byte damages across the definitions section (the subscriptions included).
N_RANDOM = 80
SEED = 17

_NAME = rb"[A-Za-z_][A-Za-z0-9_]*"


# ---------------------------------------------------------------------------------------------------------
# the log's layout, parsed here (the ULog format: a 16-byte header, then messages of size, type and body)


class Layout:
    """The messages of a ULog up to ``end``: ``msgs`` [(offset, size, type, body)] of the definitions and
    subscriptions (up to the first data message), the formats {name: [(type, count, field)]}, the
    subscriptions {msg_id: (name, multi_id, offset)} and the data messages per message id."""

    def __init__(self, data: bytes, end: int | None = None):
        end = len(data) if end is None else end
        self.msgs, self.formats, self.subs, self.count = [], {}, {}, Counter()
        pos, data_seen = 16, False
        while pos + 3 <= end:
            size, typ = struct.unpack_from("<HB", data, pos)
            if pos + 3 + size > end:
                break
            body = data[pos + 3:pos + 3 + size]
            typ = chr(typ)
            if typ == "D":
                data_seen = True
                self.count[struct.unpack_from("<H", body)[0]] += 1
            elif not data_seen:
                self.msgs.append((pos, size, typ, body))
            if typ == "F":
                name, fields = _parse_format(body)
                self.formats[name] = fields
            elif typ == "A":
                self.subs[struct.unpack_from("<H", body, 1)[0]] = (body[3:].decode(), body[0], pos)
            pos += 3 + size
        self.end = pos
        self.first_data = next(p for p, _, t, _ in self.msgs if t == "A")

    def nesting(self, name: str) -> set[str]:
        """The formats that are ``name`` or nest it (at any depth)."""
        out, grew = {name}, True
        while grew:
            grew = False
            for f, fields in self.formats.items():
                if f not in out and any(t in out for t, _, _ in fields):
                    out.add(f)
                    grew = True
        return out

    def topics_of(self, formats: set[str]) -> set[int]:
        """The message ids subscribed with one of ``formats``."""
        return {i for i, (name, _, _) in self.subs.items() if name in formats}


def _parse_format(body: bytes):
    name, _, rest = body.decode("latin-1").partition(":")
    fields = []
    for f in rest.split(";"):
        if f:
            typ, _, field = f.partition(" ")
            base, _, count = typ.partition("[")
            fields.append((base, int(count[:-1]) if count else 0, field))
    return name, fields


def _at(layout: Layout, offset: int):
    """The definitions or subscription message whose header or body holds ``offset``."""
    for m in layout.msgs:
        if m[0] <= offset < m[0] + 3 + m[1]:
            return m
    raise AssertionError(f"no message at byte {offset}")


def _touched(layout: Layout, damaged: bytes, offset: int):
    """``(message ids, names)`` that a damage at ``offset`` may cost: the subscriptions using the damaged
    format (or a format nesting it; the format its damaged name now claims too), the damaged subscription
    and those whose message id or topic and instance it now claims; and the names (intact and damaged) the
    reader may name them by."""
    pos, size, typ, intact = _at(layout, offset)
    body = damaged[pos + 3:pos + 3 + size]
    ids, names = set(), set()
    if typ == "F":
        name = _parse_format(intact)[0]
        formats = layout.nesting(name)
        m = re.match(rb"(%s):" % _NAME, body)
        if m and m.group(1).decode() in layout.formats:
            formats |= layout.nesting(m.group(1).decode())
        ids = layout.topics_of(formats)
    elif typ == "A":
        msg_id = next(i for i, (_, _, p) in layout.subs.items() if p == pos)
        ids = {msg_id}
        if len(body) >= 4:
            multi, new_id = body[0], struct.unpack_from("<H", body, 1)[0]
            new_name = body[3:].decode("latin-1")
            names.add(new_name)
            ids |= {i for i, (n, k, _) in layout.subs.items() if i == new_id or (n, k) == (new_name, multi)}
    names |= {layout.subs[i][0] for i in ids}
    names |= {f"message id {i}" for i in ids}
    return ids, names


# ---------------------------------------------------------------------------------------------------------
# one damaged copy, read and compared with the intact one


class Case:
    """The intact prefix of the log, its layout and read, and the check of one damaged copy."""

    def __init__(self, tmp_path):
        from service.telemetry import read_log

        data = _real("sample.ulg").read_bytes()
        self.layout = Layout(data, PREFIX)
        self.data = data[:self.layout.end]
        self.path = tmp_path / "damaged.ulg"
        self.intact = read_log(self._write(self.data))
        assert not [n for n in self.intact.notes if "ULog" in n], self.intact.notes
        assert {"attitude", "accel", "position_ned", "servo"} <= set(self.intact.streams)
        self.source_ids = {name: i for i, (name, multi, _) in self.layout.subs.items() if multi == 0}
        self.failures: list[str] = []
        self.n = 0

    def _write(self, data):
        self.path.write_bytes(data)
        return self.path

    def damage(self, offset: int, new: int, what: str) -> None:
        """Damage the byte at ``offset`` (to ``new``), read the copy and record what breaks the rule."""
        from service.telemetry import read_log

        if self.data[offset] == new:
            return
        self.n += 1
        bad = self.data[:offset] + bytes([new]) + self.data[offset + 1:]
        label = f"{what} (byte {offset}: {self.data[offset]:#04x} -> {new:#04x})"
        try:
            log = read_log(self._write(bad))
        except Exception as exc:  # a refusal of the whole log, or a traceback
            self.failures.append(f"{label}: {type(exc).__name__}: {str(exc)[:160]}")
            return
        problem = self._check(log, bad, offset)
        if problem:
            self.failures.append(f"{label}: {problem}")

    def _check(self, log, bad: bytes, offset: int) -> str | None:
        ids, names = _touched(self.layout, bad, offset)
        dropped = log.counters.dropped
        for key, s in self.intact.streams.items():
            msg_id = self.source_ids[s.source]
            got = log.streams.get(key)
            if got is not None:
                if not np.array_equal(got.t, s.t) or not set(got.fields) <= set(s.fields) or any(
                        not np.array_equal(got[f], s[f], equal_nan=True) for f in got.fields):
                    return f"stream {key} ({s.source}) differs from the intact file's"
                if msg_id not in ids and set(got.fields) != set(s.fields):
                    return f"stream {key} ({s.source}) lost fields {set(s.fields) - set(got.fields)}"
                continue
            if msg_id not in ids:
                return f"stream {key} ({s.source}) lost, though its topic does not use the damaged definition"
            n = self.layout.count[msg_id]
            if not any(dropped.get(("bad_format", k), 0) == n for k in names) and not (
                    n == 1 and dropped.get(("corrupt", "-"))):
                return (f"stream {key} lost: its {n} messages not counted bad_format under one of {sorted(names)} "
                        f"({log.counters.summary()})")
            if not any(k in note for k in names for note in log.notes):
                return f"stream {key} lost, not named in the notes: {log.notes}"
        for (reason, kind), n in dropped.items():
            if reason == "bad_format" and kind.split(".")[0] not in names:
                return f"bad_format counted under {kind!r} ({n}), which the damage does not touch ({sorted(names)})"
            if reason in ("bad_format", "bad_definition") and not any(kind in note for note in log.notes):
                return f"{reason} {kind!r} not named in the notes: {log.notes}"
            if reason == "corrupt" and not any(self.layout.count[i] == 1 for i in ids):
                return f"counted corrupt: {log.counters.summary()}; {log.notes}"
        return self._check_params(log, bad, offset)

    def _check_params(self, log, bad: bytes, offset: int) -> str | None:
        pos, _, typ, body = _at(self.layout, offset)
        own = body[1:1 + body[0]].decode("latin-1").partition(" ")[2] if typ == "P" else None
        for k, v in self.intact.params.items():
            if k != own and log.params.get(k) != v:
                return f"parameter {k} = {log.params.get(k)}, intact {v}"
        if own is not None and log.params.get(own) != self.intact.params.get(own):
            # the damaged parameter: read whole (a damaged length or type byte) or set aside, counted; a damaged
            # value or name (a printable character) cannot be told, nor a type byte turned into another message
            # of the same shape (an info message)
            value = pos + 4 + body[0]
            renamed = [k for k, v in log.params.items() if k not in self.intact.params and v == self.intact.params[own]]
            if (offset == pos + 2 and chr(bad[offset]) in "IMQ") or offset >= value or renamed:
                return None
            if own in log.params:
                return f"damaged parameter {own} = {log.params[own]}: expected the intact value or none"
            if not log.counters.by_reason().get("bad_parameter"):
                return f"parameter {own} lost, not counted bad_parameter"
        return None

    def verdict(self, what: str) -> None:
        assert self.n > 0
        head = "\n  ".join(self.failures[:25])
        assert not self.failures, f"{len(self.failures)} of {self.n} damaged copies ({what}) break the rule:\n  {head}"


@pytest.fixture
def case(tmp_path):
    return Case(tmp_path)


def _formats(case):
    return [m for m in case.layout.msgs if m[2] == "F"]


def _field_offsets(body: bytes):
    """Per field of a format message's body: (start of its type, start of its name, its ';')."""
    out, at = [], body.index(b":") + 1
    for f in body[at:].split(b";")[:-1]:
        out.append((at, at + f.index(b" ") + 1, at + len(f)))
        at += len(f) + 1
    return out


def _format_damages(data: bytes, pos: int, body: bytes) -> dict:
    """The kinds of damage of the format message at ``pos``: {kind: (offset, new byte)}."""
    b, colon = pos + 3, body.index(b":")
    fields = _field_offsets(body)
    mid = fields[len(fields) // 2]
    out = {
        "name renamed": (b + colon // 2, ord("x")),
        "':' -> ';'": (b + colon, ord(";")),
        "timestamp's type": (b + fields[0][0] + 1, ord("x")),
        "'timestamp' renamed": (b + fields[0][1] + 4, ord("x")),
        "a field's type not a name": (b + mid[0], ord("#")),
        "a field renamed": (b + mid[1], ord("z")),
        "last ';' -> ' '": (b + fields[-1][2], ord(" ")),
        "length byte + 1": (pos, (data[pos] + 1) % 256),
        "length byte - 3": (pos, (data[pos] - 3) % 256),
        "length high byte": (pos + 1, data[pos + 1] ^ 1),
        "type byte": (pos + 2, ord("G")),
    }
    digits = [i for i in range(1, len(body)) if body[i - 1] == ord("[")]
    if digits:
        out["an array size"] = (b + digits[0], ord("7") if body[digits[0]] != ord("7") else ord("3"))
    return out


def _rotating(kinds: dict, k: int, n: int):
    """``n`` of ``kinds``, the ``k``-th message's share: over the messages, every kind as often."""
    names = sorted(kinds)
    return [(name, kinds[name]) for name in (names[(k * n + j) % len(names)] for j in range(min(n, len(names))))]


# ---------------------------------------------------------------------------------------------------------
# the tests


def test_every_format_message_damaged_costs_only_its_topics(case):
    """Every format message of the log, three kinds of damage each, taken in turn from: its name, the
    timestamp field's type and name, a middle field's type and name, its ':' and last ';', an array size,
    its length bytes and its type byte."""
    for k, (pos, _, _, body) in enumerate(_formats(case)):
        for kind, (at, new) in _rotating(_format_damages(case.data, pos, body), k, 3):
            case.damage(at, new, f"format {k} ({_parse_format(body)[0]}): {kind}")
    case.verdict("each format message")


@pytest.mark.parametrize("topic", ["vehicle_attitude", "sensor_combined", "actuator_outputs",
                                   "vehicle_local_position", "esc_report", "position_setpoint_triplet"])
def test_every_field_of_a_format_damaged_costs_only_its_topics(case, topic):
    """Every field of the formats the reader uses (and of a nested format, and of one that nests others),
    one or two damages each, in turn: its type's first or last byte, its name's first byte, the space, the
    ';' after it."""
    pos, _, _, body = next(m for m in _formats(case) if _parse_format(m[3])[0] == topic)
    b = pos + 3
    for i, (t, n, end) in enumerate(_field_offsets(body)):
        kinds = {"type's first byte": (b + t, ord("x")),
                 "type's last byte": (b + n - 2, ord("0") if body[n - 3:n - 2] == b"[" else ord("x")),
                 "name's first byte": (b + n, ord("q")), "the space": (b + n - 1, ord("_")),
                 "its ';'": (b + end, ord(":"))}
        for kind, (at, new) in _rotating(kinds, i, 2 if len(body) < 400 else 1):
            case.damage(at, new, f"{topic} field {i}: {kind}")
    case.verdict(f"the fields of {topic}")


def test_every_subscription_message_damaged_costs_only_its_topic(case):
    """Every subscription message (``A``), two kinds of damage each, in turn: its instance, its message id
    (to another's, to an unused one), its topic name, its length and type bytes."""
    ids = sorted(case.layout.subs)
    for k, (pos, size, _, body) in enumerate(m for m in case.layout.msgs if m[2] == "A"):
        b = pos + 3
        kinds = {"instance": (b, body[0] + 1), "message id -> another's": (b + 1, ids[(k + 1) % len(ids)]),
                 "message id + 256": (b + 2, 1), "topic renamed": (b + 3 + (size - 3) // 2, ord("x")),
                 "length byte": (pos, case.data[pos] + (1 if k % 2 else -1)), "type byte": (pos + 2, ord("B"))}
        for kind, (at, new) in _rotating(kinds, k, 2):
            case.damage(at, new, f"subscription {k} ({body[3:].decode()}): {kind}")
    case.verdict("each subscription message")


def test_info_and_parameter_messages_damaged_cost_at_most_themselves(case):
    """Info messages and a sample of the parameter messages (their key length, type and name, their length
    and type bytes): no topic is lost; a parameter is read whole or counted ``bad_parameter``."""
    msgs = [m for m in case.layout.msgs if m[2] in "IP"]
    for k, (pos, _, typ, body) in enumerate(msgs[:5] + msgs[5::50] + msgs[-2:]):
        b = pos + 3
        kinds = {"key length": (b, body[0] + 1), "key type": (b + 2, ord("x")),
                 "key name": (b + body[0], ord("#")), "length byte": (pos, case.data[pos] + 1),
                 "type byte": (pos + 2, ord("G"))}
        for kind, (at, new) in _rotating(kinds, k, 2):
            case.damage(at, new, f"{typ} message {k}: {kind}")
    case.verdict("info and parameter messages")


def test_random_bytes_of_the_definitions_section_cost_only_what_they_touch(case):
    """Seeded random single bytes, random values, anywhere from the first message to the first data message."""
    rng = random.Random(SEED)
    last = case.layout.msgs[-1]
    for _ in range(N_RANDOM):
        at = rng.randrange(16, last[0] + 3 + last[1])
        case.damage(at, rng.randrange(256), f"random byte in a {_at(case.layout, at)[2]} message")
    case.verdict("random bytes")


#: The issue's measurements, on the whole log: (a) one byte of a field name (sensor_combined's 'timestamp') or
#: a field type (vehicle_attitude's first 'float') made pyulog stop reading (the log refused, or cut at the
#: topic's first message); (b) vehicle_attitude's format renamed lost the topic, counted only 'corrupt 1'.
ISSUE_CASES = {
    "sensor_combined 'timestamp' renamed": (b"sensor_combined:uint64_t timestamp;", 3, b"x"),
    "vehicle_attitude 'float' damaged": (b"vehicle_attitude:uint64_t timestamp;float", 3, b"x"),
    "vehicle_attitude renamed": (b"Fvehicle_attitude:", 2, b"x"),
}


def _issue_case(what, tmp_path):
    find, from_end, new = ISSUE_CASES[what]
    data = _real("sample.ulg").read_bytes()
    at = data.index(find) + len(find) - from_end
    bad = tmp_path / "damaged.ulg"
    bad.write_bytes(data[:at] + new + data[at + 1:])
    return bad, find.lstrip(b"F").split(b":")[0].decode(), Layout(data)


@pytest.mark.parametrize("what", list(ISSUE_CASES))
def test_the_issues_damaged_formats_cost_their_topic_only(what, tmp_path):
    """The whole log: every stream but the damaged topic's is the intact one, and the lost topic's messages
    are counted ``bad_format`` and it is named in the notes (no 'corrupt')."""
    from service.telemetry import read_log

    bad, topic, layout = _issue_case(what, tmp_path)
    intact, log = read_log(_real("sample.ulg")), read_log(bad)
    for k, s in intact.streams.items():
        if s.source != topic:
            np.testing.assert_array_equal(log.streams[k].t, s.t, err_msg=k)
            for f in s.fields:
                np.testing.assert_array_equal(log.streams[k][f], s[f], err_msg=f"{k}.{f}")
        else:
            assert k not in log.streams
    msg_id = next(i for i, (n, _, _) in layout.subs.items() if n == topic)
    assert log.counters.dropped[("bad_format", topic)] == layout.count[msg_id], log.counters.summary()
    assert any(topic in n for n in log.notes) and "corrupt" not in log.counters.by_reason(), log.notes


def test_qsam_replay_of_a_damaged_format_replays_the_rest(replay_table, tmp_path):
    """``qsam replay`` of the log with sensor_combined's 'timestamp' renamed (the issue's (a): refused or cut
    before): it replays (exit 0) and its counts line has the lost topic's ``bad_format``."""
    bad, topic, layout = _issue_case("sensor_combined 'timestamp' renamed", tmp_path)
    p = _qsam("replay", str(bad), "--table", str(replay_table), "--out", str(tmp_path / "b.csv"), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    n = layout.count[next(i for i, (name, _, _) in layout.subs.items() if name == topic)]
    assert f"bad_format {n}" in p.stdout, p.stdout
