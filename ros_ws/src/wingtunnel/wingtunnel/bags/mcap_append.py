"""Append Message records to an ``mcap`` library :class:`~mcap.writer.Writer` at a fraction of its cost.

``Writer.add_message`` builds a ``Message`` object and writes its record field by field (about a dozen
``struct``/stream calls per message, ~6 us): most of a bag recorder's own time per message.
:class:`MessageAppender` does the same bookkeeping - the Statistics record's times and counts, the open
chunk's time range and message index, the record itself (one ``struct`` call for the record header and fixed
fields), closing the chunk once it is over the writer's chunk size - on the writer's own state, and writes
the chunk's message indexes in one call each, so the file is **byte-identical** to what ``add_message``
writes (``tests/bags/test_mcap_append.py`` compares the two).

It reads the writer's private state, so it checks that state at construction and falls back to
``add_message`` when the installed ``mcap`` keeps it differently (or the writer does not chunk):
:attr:`MessageAppender.fast` says which path is in use.
"""

from __future__ import annotations

import struct
from itertools import chain
from typing import Any

from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["MessageAppender"]

_MESSAGE_OPCODE = 0x05
_RECORD = struct.Struct("<BQHIQQ")
"""opcode, record length, then the Message record's channel_id (uint16), sequence (uint32), log_time,
publish_time (uint64); the data follows."""
_FIXED = 2 + 4 + 8 + 8
_MESSAGE_INDEX_OPCODE = 0x07
_INDEX_HEAD = struct.Struct("<BQHI")
"""opcode, record length, channel_id (uint16), byte length of the (log_time, offset) uint64 pairs."""


class _PackedMessageIndex(MessageIndex):
    """A chunk's MessageIndex record written in two ``struct`` calls instead of two per message."""

    def write(self, stream: Any) -> None:
        n = len(self.records)
        stream.write(_INDEX_HEAD.pack(_MESSAGE_INDEX_OPCODE, 2 + 4 + 16 * n, self.channel_id, 16 * n))
        stream.write(struct.pack(f"<{2 * n}Q", *chain.from_iterable(self.records)))


class MessageAppender:
    """``add(channel_id, log_time, data, publish_time)``: :meth:`mcap.writer.Writer.add_message` (sequence 0).

    Parameters
    ----------
    writer
        A started ``mcap`` writer. Records other than messages still go through its own methods.
    """

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        state = _private_state(writer)
        self.fast = state is not None
        if state is None:
            self.add = self._add_slow  # type: ignore[method-assign]
        else:
            self._stats, self._chunk, self._chunk_size, self._finalize = state

    def _add_slow(self, channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        self.writer.add_message(channel_id=channel_id, log_time=log_time, data=data,
                                publish_time=publish_time)

    def add(self, channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        """Append one message (``data``: the serialized payload, ``bytes``)."""
        st = self._stats
        if st.message_count == 0 or log_time < st.message_start_time:
            st.message_start_time = log_time
        if log_time > st.message_end_time:
            st.message_end_time = log_time
        st.channel_message_counts[channel_id] += 1
        st.message_count += 1
        chunk = self._chunk
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = _PackedMessageIndex(channel_id=channel_id, records=[])
            chunk.message_indices[channel_id] = index
        buf = chunk.record_writer._buffer
        index.records.append((log_time, buf.tell()))
        chunk.num_messages += 1
        buf.write(_RECORD.pack(_MESSAGE_OPCODE, _FIXED + len(data), channel_id, 0, log_time, publish_time))
        buf.write(data)
        if buf.tell() > self._chunk_size:
            self._finalize()


def _private_state(writer: Writer) -> tuple[Any, Any, int, Any] | None:
    """(statistics, chunk builder, chunk size, finalize-chunk method) of ``writer``, or ``None`` when this
    ``mcap`` version does not keep them as 1.x does."""
    try:
        stats = writer._Writer__statistics  # type: ignore[attr-defined]
        chunk = writer._Writer__chunk_builder  # type: ignore[attr-defined]
        size = int(writer._Writer__chunk_size)  # type: ignore[attr-defined]
        finalize = writer._Writer__finalize_chunk  # type: ignore[attr-defined]
        if chunk is None:
            return None
        for name in ("message_count", "message_start_time", "message_end_time", "channel_message_counts"):
            getattr(stats, name)
        for name in ("num_messages", "message_start_time", "message_end_time", "message_indices"):
            getattr(chunk, name)
        buf = chunk.record_writer._buffer
        if not (callable(buf.tell) and callable(buf.write) and callable(finalize)):
            return None
    except (AttributeError, TypeError, ValueError):
        return None
    return stats, chunk, size, finalize
