"""The zenoh link (eclipse-zenoh 1.x): the JSON state in, predictions, advisories, status and spheres out.

Default session: peer mode on explicit loopback endpoints, multicast scouting off, no router. Key expressions
(``P`` = ``[zenoh] prefix``, default ``qsam``; payloads JSON, docs/service.md §6):

- ``[zenoh] state_key`` (default ``qsam/state``): the state input, subscribed with a drop-oldest
  ``RingChannel``; a receive thread drains it into the work ring;
- ``P/prediction``: one object per prediction; ``P/advisory``: advisory changes; ``P/status``: ``ok`` /
  ``stale`` / ``stopping`` with the health counters, at 1 Hz and at every change; ``P/sphere``: the table's
  OASPL sphere at the current state at ``sphere_rate_hz``;
- ``P/alive``: a liveliness token, undeclared when the daemon stops.
"""

from __future__ import annotations

import json
import threading
import time

from service.health import log


def session_config(settings):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(settings.mode))
    c.insert_json5("scouting/multicast/enabled", json.dumps(bool(settings.multicast_scouting)))
    c.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    c.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    return c


class ZenohLink:
    def __init__(self, settings, ring, health):
        import zenoh

        from tablegen.errors import InputRangeError

        zenoh.init_log_from_env_or("error")
        self.settings, self.ring, self.health = settings, ring, health
        try:
            self.session = zenoh.open(session_config(settings))
        except zenoh.ZError as exc:
            from service.config import zenoh_reason

            raise InputRangeError(f"zenoh: cannot open the session on listen {list(settings.listen)}, connect "
                                  f"{list(settings.connect)}: {zenoh_reason(exc)}; expected free local "
                                  "endpoints ([zenoh] listen)") from None
        p = settings.prefix
        self.keys = {k: f"{p}/{k}" for k in ("prediction", "advisory", "status", "sphere", "alive")}
        self.sub = None
        self.thread = None
        try:
            self.pubs = {k: self.session.declare_publisher(v) for k, v in self.keys.items() if k != "alive"}
            self.token = self.session.liveliness().declare_token(self.keys["alive"])
            if settings.state_key:
                self.sub = self.session.declare_subscriber(settings.state_key,
                                                           zenoh.handlers.RingChannel(settings.ring))
        except Exception:
            self.session.close()  # nothing declared so far outlives the failed start
            raise
        if self.sub is not None:
            self.thread = threading.Thread(target=self._run, args=(self.sub.handler,), name="rx-zenoh", daemon=True)
            self.thread.start()

    def _run(self, handler):
        while True:
            try:
                sample = handler.recv()
            except Exception:
                return
            now = time.perf_counter()
            self.health.count_in("zenoh")
            self.ring.put(("zenoh", now, sample.payload.to_bytes()))

    def put(self, kind: str, payload: bytes) -> None:
        self.pubs[kind].put(payload)

    def close(self) -> None:
        """Undeclare the subscriber, the publishers and the token, then close the session."""
        try:
            if self.sub is not None:
                self.sub.undeclare()
                if self.thread is not None:
                    self.thread.join(1.0)
            self.token.undeclare()
            for pub in self.pubs.values():
                pub.undeclare()
        finally:
            self.session.close()
        log("zenoh_closed", keys=self.keys)
