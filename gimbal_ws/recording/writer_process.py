"""A ``RunWriter`` in a process of its own: what a real-time composed graph records with.

In a composed graph every node and the recorder share one thread; a ``RunWriter`` there turns each
chunk's messages into MCAP records and compresses them in that thread (every ~200 steps, 2-5 ms
during which no tick can start), and a writer thread of the same process made it worse (the
graph's thread waited for the GIL held by a thread the loaded machine did not schedule:
docs/realtime.md). ``ProcessWriter`` has the ``RunWriter`` calls the recorder node makes, and hands
them to ``python -m gimbal_ws.recording.writer_process`` (a child with its own ``RunWriter``, its
own interpreter and GIL) over a pipe: the messages as packed batches of SEND_BYTES, every other
call pickled. The pipe's writing end does not block: what the pipe does not take now waits in
this process's buffer and goes with the next send (a child the machine does not schedule costs the
graph nothing). At ``close()`` the rest is sent, the child closes the bag and answers with its
counts (derived topics included). The child's stdin closing without a close (this process died)
makes it close the bag with what it has, as a killed ``RunWriter`` keeps every chunk written.
"""

from __future__ import annotations

import fcntl
import os
import pickle
import select
import struct
import subprocess
import sys
from collections import Counter
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, BinaryIO

from gimbal_common.ros.wire import stamp_ns

from gimbal_ws.common.process import python_module
from gimbal_ws.recording.writer import RunWriter, check_metadata

SEND_BYTES = 8192  # messages buffered before a send (about 6 steps of the full graph)
WRITE_MAX = 65536  # bytes one write hands the pipe while the graph runs (a bounded copy)
PIPE_BYTES = 1 << 20  # the pipe's capacity asked for (the system's default limit)
CLOSE_TIMEOUT_S = 60.0  # the child's close (the last chunk, the summary) before it is killed
IDLE_FLUSH_S = 0.1  # the child's wait for input before it lets RunWriter flush an old chunk

_FRAME = struct.Struct("<cI")  # kind, payload length
_MESSAGE = struct.Struct("<HqqI")  # channel, log time, publish time, data length
MESSAGES, CALL = b"M", b"C"


class WriterProcessError(RuntimeError):
    """The writer process failed: the recording is not complete."""


class ProcessWriter:
    """``RunWriter(path, metadata, derive_tf=...)``'s recorder-node calls, done in a child process."""

    def __init__(
        self, path: Path, metadata: Mapping[str, Mapping[str, str]] | None = None, *, derive_tf: bool = False
    ) -> None:
        self.path = Path(path)
        self._proc = subprocess.Popen(
            python_module("gimbal_ws.recording.writer_process"),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )
        self._fd = self._proc.stdin.fileno()
        with _suppress_os_error():
            fcntl.fcntl(self._fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        os.set_blocking(self._fd, False)
        self._channels: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self._counts: Counter[str] = Counter()
        self._batch = bytearray()
        self._out = bytearray()  # framed bytes the pipe has not taken yet
        self._closed = False
        self._final: dict[str, int] | None = None
        self._call("open", str(self.path), {k: dict(v) for k, v in (metadata or {}).items()}, derive_tf)
        self._reply("open")  # the bag is created (or its error raised here, as RunWriter raises it)

    # -- the RunWriter calls of RecorderNode ----------------------------------------------------
    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def topics(self) -> dict[str, str]:
        return dict(self._types)

    def has_topic(self, topic: str) -> bool:
        return topic in self._channels

    def add_topic(self, topic: str, type_name: str, qos: Any = None) -> None:
        if topic in self._channels:
            return
        self._channels[topic] = len(self._channels)
        self._types[topic] = type_name
        self._call("add_topic", topic, type_name, qos)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        check_metadata(name, data)  # here, where the caller is
        self._call("add_metadata", name, dict(data))

    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        if self._closed:
            raise RuntimeError(f"{self.path} is closed")
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f"topic {topic!r} not registered: call add_topic first")
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        if not (0 <= log_time_ns < 2**63 and 0 <= publish < 2**63):
            raise ValueError(f"{self.path}: a message's log or publish time: {log_time_ns}, {publish}")
        batch = self._batch
        batch += _MESSAGE.pack(channel, log_time_ns, publish, len(cdr))
        batch += cdr
        self._counts[topic] += 1
        if len(batch) >= SEND_BYTES:
            self._send_batch()

    def stamped_sink(self, topic: str) -> Callable[[bytes], None]:
        """``RunWriter.stamped_sink``: ``write(topic, cdr, t, t)`` at the header stamp ``t``; nothing
        once closed."""
        write = self.write

        def sink(data: bytes) -> None:
            if not self._closed:
                t = stamp_ns(data)
                write(topic, data, t, t)

        return sink

    def maybe_flush(self) -> None:
        """Send what is buffered (the recorder's idle timer); the child flushes old chunks itself."""
        if not self._closed:
            self._send_batch()

    def counts(self) -> dict[str, int]:
        """The messages written per topic (after close: the bag's, derived topics included)."""
        return dict(self._final) if self._final is not None else dict(self._counts)

    def close(self) -> dict[str, int]:
        """Send the rest, let the child close the bag; its counts. Raises WriterProcessError if the
        child failed (its error is on stderr)."""
        if self._closed:
            return self.counts()
        self._closed = True
        try:
            os.set_blocking(self._fd, True)
            self._call("close")
            self._drain_out(block=True)
            self._proc.stdin.close()
            self._final = self._reply("close")
        except OSError as exc:  # the pipe is gone
            raise WriterProcessError(f"{self.path}: the writer process is gone ({exc})") from None
        finally:
            self._end()
        return self.counts()

    def _reply(self, call: str) -> Any:
        """The child's answer to ``call`` (its error raised here; WriterProcessError if none came)."""
        head = self._proc.stdout.read(4)
        if len(head) == 4:
            status, value = pickle.loads(self._proc.stdout.read(int.from_bytes(head, "little")))
            if status == "ok":
                return value
            self._end()
            raise value
        self._end()
        raise WriterProcessError(
            f"{self.path}: the writer process gave no answer to {call} (see its error above)"
        )

    def _end(self) -> None:
        """The child's exit awaited (at most CLOSE_TIMEOUT_S, then killed); its pipes closed."""
        self._closed = True
        for stream in (self._proc.stdin, self._proc.stdout):
            with _suppress_os_error():
                stream.close()
        try:
            self._proc.wait(CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()

    # -- the pipe ---------------------------------------------------------------------------------
    def _call(self, name: str, *args: Any) -> None:
        self._send_batch()  # the messages written before this call go first
        payload = pickle.dumps((name, args))
        self._out += _FRAME.pack(CALL, len(payload)) + payload
        self._drain_out(block=False)

    def _send_batch(self) -> None:
        if self._batch:
            self._out += _FRAME.pack(MESSAGES, len(self._batch))
            self._out += self._batch
            self._batch = bytearray()
        self._drain_out(block=False)

    def _drain_out(self, block: bool) -> None:
        """Into the pipe what it takes now (``block``: all of it)."""
        out = self._out
        while out:
            try:
                n = os.write(self._fd, memoryview(out)[:WRITE_MAX])
            except BlockingIOError:
                if not block:
                    return
                continue
            except OSError as exc:  # the child is gone (a broken pipe)
                raise WriterProcessError(f"{self.path}: the writer process is gone ({exc})") from None
            del out[:n]


class _suppress_os_error:
    """F_SETPIPE_SZ may be refused (a lower limit): the default pipe then does."""

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: object, exc: object, tb: object) -> bool:
        return isinstance(exc, OSError)


def _read_exact(fd: int, n: int) -> bytes | None:
    """``n`` bytes of ``fd`` (None: it ended first)."""
    data = bytearray()
    while len(data) < n:
        part = os.read(fd, n - len(data))
        if not part:
            return None
        data += part
    return bytes(data)


def _answer(out: BinaryIO, status: str, value: Any) -> None:
    data = pickle.dumps((status, value))
    out.write(len(data).to_bytes(4, "little") + data)
    out.flush()


def serve(fd: int, out: BinaryIO) -> int:
    """The child: apply the frames read from ``fd`` to a RunWriter until ``close`` (or the end of
    its input: the parent died), then answer the counts on ``out``. An error of ``open`` (the
    bag cannot be created) is answered to the parent, which raises it."""
    writer: RunWriter | None = None
    channels: list[str] = []
    while True:
        if writer is not None and not select.select([fd], [], [], IDLE_FLUSH_S)[0]:
            writer.maybe_flush()
            continue
        head = _read_exact(fd, _FRAME.size)
        if head is None:
            break
        kind, length = _FRAME.unpack(head)
        payload = _read_exact(fd, length)
        if payload is None:
            break
        if kind == MESSAGES:
            _write_batch(writer, channels, memoryview(payload))
            continue
        name, args = pickle.loads(payload)
        if name == "open":
            path, metadata, derive_tf = args
            try:
                writer = RunWriter(Path(path), metadata, derive_tf=derive_tf)
            except Exception as exc:  # noqa: BLE001 - the parent raises it
                _answer(out, "error", exc)
                return 1
            _answer(out, "ok", None)
        elif name == "add_topic":
            channels.append(args[0])
            writer.add_topic(*args)
        elif name == "add_metadata":
            writer.add_metadata(*args)
        elif name == "close":
            break
    if writer is None:
        return 1
    _answer(out, "ok", writer.close())
    return 0


def _write_batch(writer: Any, channels: list[str], data: memoryview) -> None:
    at, end, unpack, size = 0, len(data), _MESSAGE.unpack_from, _MESSAGE.size
    while at < end:
        channel, log_time, publish_time, n = unpack(data, at)
        at += size
        writer.write(channels[channel], bytes(data[at : at + n]), log_time, publish_time)
        at += n


if __name__ == "__main__":
    # The end of stdin is the parent's end (a close, or its death): a signal to its process group
    # (a stop by hand) does not cut the bag short.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sys.exit(serve(sys.stdin.fileno(), sys.stdout.buffer))
