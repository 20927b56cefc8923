"""The MCAP library's `Writer` with a shorter path for each message: the same records in the
same bytes, in a third of the time.

The library builds a `Message` record object per message and writes it field by field through
its `RecordBuilder` (seven calls of `struct.pack` and a seek back to fill in the length); a run
records about 26 000 messages. Here the record is one `struct.pack` and the data, appended to
the chunk the library keeps, with the chunk's message index and the file's statistics kept as
the library keeps them; everything else (chunks, compression, indexes, the summary) is the
library's own code. The shorter path reaches into the library's private state, so it is taken
only where that state is as it expects (the mcap release this was written against, 1.6); any
other release falls back to the library's `add_message`, and tests/test_mcap_writer.py compares
whole files written both ways.
"""

from __future__ import annotations

import struct
from typing import IO, Any

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

# A Message record: opcode, record length, channel id, sequence, log time, publish time; data.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED = _MESSAGE_HEAD.size - 9  # the record's length counts what follows opcode+length


class MessageWriter(Writer):
    """`mcap.writer.Writer` whose `add_message` writes each record in one step."""

    def __init__(self, output: IO[Any], **options: Any) -> None:
        super().__init__(output, **options)
        self._stats = getattr(self, "_Writer__statistics", None)
        self._chunk = getattr(self, "_Writer__chunk_builder", None)
        self._chunk_size = getattr(self, "_Writer__chunk_size", None)
        self._finalize = getattr(self, "_Writer__finalize_chunk", None)
        builder = getattr(self._chunk, "record_writer", None)
        self._fast = (self._stats is not None and self._finalize is not None
                      and isinstance(self._chunk_size, int)
                      and hasattr(builder, "_buffer")
                      and hasattr(self._chunk, "message_indices")
                      and hasattr(self._chunk, "num_messages"))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        if not self._fast:
            super().add_message(channel_id, log_time, data, publish_time, sequence)
            return
        # The file's statistics, as Writer.add_message keeps them.
        stats = self._stats
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        # The chunk's times and index, as ChunkBuilder.add_message keeps them.
        chunk = self._chunk
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        buf = chunk.record_writer._buffer  # replaced by a new one as each chunk ends
        offset = buf.tell()
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = chunk.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                     records=[])
        index.records.append((log_time, offset))
        chunk.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id,
                                     sequence, log_time, publish_time))
        buf.write(data)
        if buf.tell() > self._chunk_size:
            self._finalize()
