"""Every job recorded to MCAP: robot state (decimated), wrench, process state and events, detections.

The bus's messages are JSON with a JSON schema generated from their msgspec struct (``msgspec.json.schema``,
references inlined), so Foxglove shows them field by field. Beside them, in Foxglove's own schemas (protobuf), the
3D scene the live view shows (``services.common.foxglove_scene.Recording``): the links' transforms, the robot,
cell and parts as scene entities, the planned path, the force arrow and the camera previews (images only there),
so a recording replays in the live view's layout. A job's recording opens when the
process state leaves Idle and closes POSTROLL_S after Complete, Stopped or Aborted (at once when another job
starts); the events just before the opening (the start command) are kept in a short pre-roll.

Bus callbacks only ``put_nowait`` onto a bounded queue; one writer thread encodes and writes.
When the queue is full the message is dropped and counted: the recorder never slows the bus.
"""

from __future__ import annotations

import collections
import datetime
import json
import logging
import queue
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
from mcap.reader import make_reader
from mcap.writer import Writer

import schemas
from services.common.foxglove_scene import Recording, json_schema

log = logging.getLogger("api.recorder")
END_PACKML = frozenset({"Complete", "Stopped", "Aborted"})
PANELS_TOPIC = "/process/panels"  # the process's per-panel records (PanelRecord), after each step of a panel
PREROLL_S = 2.0
# a job's recording stays open this long after its end state [s]: the last panel record and events are published
# just before it, on other keys, and may be delivered just after it
POSTROLL_S = 1.0
_SAFE = re.compile(r"[^A-Za-z0-9_\-]+")
_json = msgspec.json.Encoder()


@dataclass(frozen=True)
class _Msg:
    topic: str
    msg: Any  # a msgspec struct
    log_time_ns: int


@dataclass(frozen=True)
class _Open:
    job: str
    name: str


class _Close:
    pass


class Recorder:
    """Records jobs to ``directory/<job>_<UTC time>.mcap``; feed it with :meth:`on_state` and :meth:`offer`."""

    def __init__(
        self,
        directory: Path,
        *,
        queue_size: int = 4096,
        periods: dict[str, float] | None = None,
        clock_ns: Callable[[], int] = time.time_ns,
        foxglove: Recording | None = None,
    ) -> None:
        self.directory = directory
        self.foxglove = foxglove
        self.periods = dict(periods or {})  # topic -> shortest interval between two recorded messages [s]
        self._clock_ns = clock_ns
        self.queue_size = queue_size
        self._queue: queue.Queue[_Msg | _Open | _Close | None] = queue.Queue()  # bounded by _pending
        self._pending = 0  # messages queued, not yet written
        self._pending_lock = threading.Lock()
        self._lock = threading.Lock()
        self._job = ""
        self._current: str | None = None  # file name of the job's recording, open for its messages
        self._closing: set[str] = set()  # closed to new messages, not yet finished by the writer thread
        self._ending: str | None = None  # the recording whose job has ended, closing after POSTROLL_S
        self._last: dict[str, int] = {}
        self._preroll: collections.deque[_Msg] = collections.deque(maxlen=64)
        self.dropped = 0
        self.written = 0
        self.errors = 0
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    # ---- feeding (bus threads) --------------------------------------------------------------

    def on_state(self, state: schemas.ProcessState) -> None:
        """Open or close the job's recording as the process state says, then record the state."""
        now = self._clock_ns()
        with self._lock:
            if self._current is not None and (state.job != self._job or state.packml == "Idle"):
                self._close_current()  # another job started (or we missed its end)
            if self._current is None and state.job and state.packml not in END_PACKML | {"Idle"}:
                stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S%fZ")
                self._job, self._current = state.job, f"{_SAFE.sub('_', state.job)}_{stamp}.mcap"
                self._put(_Open(state.job, self._current))
                horizon = now - int(PREROLL_S * 1e9)
                for m in self._preroll:
                    if m.log_time_ns >= horizon:
                        self._put(m)
                self._preroll.clear()
            self._record("/process/state", state, now, decimate=False)
            if self._current is not None and state.packml in END_PACKML and self._ending is None:
                ending = self._ending = self._current
                timer = threading.Timer(POSTROLL_S, self._end, args=(ending,))
                timer.daemon = True
                timer.start()
            elif state.packml not in END_PACKML:
                self._ending = None  # resumed within the post-roll (clear after a fault): the same recording goes on

    def _end(self, name: str) -> None:
        with self._lock:
            if self._current == name and self._ending == name:
                self._close_current()

    def _close_current(self) -> None:
        """Queue the current file's close (``_lock`` held): it stays active until the writer has finished it."""
        assert self._current is not None
        self._closing.add(self._current)
        self._put(_Close())
        self._current = self._ending = None

    @property
    def active(self) -> str | None:
        """The recording still being written: the job's, else one whose close the writer has not finished (a reader
        of it before then would find no footer)."""
        with self._lock:
            return self._current or next(iter(sorted(self._closing)), None)

    def _finished(self, writer: _File) -> None:
        try:
            writer.finish()
        finally:  # a file that failed to finish is not written any more either: never listed active for good
            with self._lock:
                self._closing.discard(writer.path.name)

    def offer(self, topic: str, msg: Any) -> None:
        """Record ``msg`` on ``topic`` if a job is being recorded (decimated per ``periods``)."""
        now = self._clock_ns()
        with self._lock:
            self._record(topic, msg, now, decimate=True)

    def _record(self, topic: str, msg: Any, now: int, *, decimate: bool) -> None:
        item = _Msg(topic, msg, now)
        if self._current is None:
            if topic.startswith("/process/"):
                self._preroll.append(item)
            return
        if decimate and (period := self.periods.get(topic)):
            if now - self._last.get(topic, -(2**62)) < period * 1e9:
                return
            self._last[topic] = now
        self._put(item)

    def _put(self, item: _Msg | _Open | _Close) -> None:
        """Queue ``item``; messages beyond ``queue_size`` waiting are dropped and counted
        (file boundaries never are)."""
        if isinstance(item, _Msg):
            with self._pending_lock:
                if self._pending >= self.queue_size:
                    self.dropped += 1
                    return
                self._pending += 1
        self._queue.put_nowait(item)

    def close(self, timeout: float = 5.0) -> None:
        """Finish the open recording and stop the writer."""
        with self._lock:
            if self._current is not None:
                self._close_current()
        self._queue.put(None)
        self._thread.join(timeout)

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until the writer has taken everything queued so far (tests, shutdown)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._queue.unfinished_tasks == 0:
                return True
            time.sleep(0.01)
        return False

    # ---- the writer thread ------------------------------------------------------------------

    def _run(self) -> None:
        writer: _File | None = None
        while True:
            item = self._queue.get()
            try:
                if item is None:
                    if writer is not None:
                        self._finished(writer)
                    return
                if isinstance(item, _Open):
                    if writer is not None:
                        self._finished(writer)
                    writer = _File(self.directory, item.name, item.job, self.foxglove)
                elif isinstance(item, _Close):
                    if writer is not None:
                        closing, writer = writer, None
                        self._finished(closing)
                else:
                    with self._pending_lock:
                        self._pending -= 1
                    if writer is not None:
                        writer.add(item)
                        self.written += 1
            except Exception:  # noqa: BLE001 - a bad message or a full disk must not kill the recorder
                self.errors += 1
                if self.errors <= 3:
                    log.exception("recording failed")
            finally:
                self._queue.task_done()


class _File:
    """One open MCAP file with its schemas and channels registered on first use."""

    def __init__(self, directory: Path, name: str, job: str, foxglove: Recording | None = None) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        self.path = directory / name
        self._stream = self.path.open("wb")
        self._writer = Writer(self._stream)
        self._writer.start(profile="", library="panel-cell api")
        self._writer.add_metadata("job", {"job": job})
        self._schemas: dict[type, int] = {}
        self._channels: dict[str, int] = {}
        self._seq = 0
        self.foxglove = foxglove
        log.info("recording job %s to %s", job, self.path)
        if foxglove is not None:
            now = time.time_ns()
            for topic, msg in foxglove.opening(now):
                self._write(topic, msg, now)

    def add(self, item: _Msg) -> None:
        if not isinstance(item.msg, schemas.CameraFrame):  # images only as Foxglove's CompressedImage
            self._write(item.topic, item.msg, item.log_time_ns)
        if self.foxglove is not None:
            for topic, msg in self.foxglove.derive(item.msg, item.log_time_ns):
                self._write(topic, msg, item.log_time_ns)

    def _write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """A msgspec struct as JSON, a Foxglove message as protobuf, each channel and schema registered once."""
        kind = type(msg)
        channel = self._channels.get(topic)
        foxglove_kind = hasattr(kind, "get_schema")
        if channel is None:
            schema = self._schemas.get(kind)
            if schema is None:
                if foxglove_kind:
                    fs = kind.get_schema()
                    schema = self._writer.register_schema(fs.name, fs.encoding, fs.data)
                else:
                    schema = self._writer.register_schema(kind.__name__, "jsonschema", json_schema(kind))
                self._schemas[kind] = schema
            channel = self._writer.register_channel(topic, "protobuf" if foxglove_kind else "json", schema)
            self._channels[topic] = channel
        self._seq += 1
        data = msg.encode() if foxglove_kind else _json.encode(msg)
        self._writer.add_message(channel, log_time=log_time_ns, data=data, publish_time=log_time_ns, sequence=self._seq)

    def finish(self) -> None:
        try:
            self._writer.finish()
        finally:
            self._stream.close()
        log.info("recording %s closed (%d messages)", self.path.name, self._seq)


# ---- reading back ---------------------------------------------------------------------------


def messages(path: Path, topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, dict[str, Any]]]:
    """``(topic, schema name, message)`` of every JSON message of a recording (of ``topics`` only, if given), in
    log-time order. A finished file's chunk index lets the reader skip the chunks that hold none of ``topics``."""
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=topics):
            if channel.message_encoding == "json":
                yield channel.topic, schema.name if schema else "", json.loads(message.data)


def job_of(path: Path) -> str:
    """The job a recording is of (from its metadata), '' if unreadable."""
    try:
        with path.open("rb") as f:
            for record in make_reader(f).iter_metadata():
                if record.name == "job":
                    return record.metadata.get("job", "")
    except Exception:  # noqa: BLE001 - a truncated file (killed while writing) still lists
        pass
    return ""
