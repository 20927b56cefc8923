"""The recorder's MCAP writer writes each message in one step of its own: the file must be the
bytes the library's Writer writes for the same calls, chunks, indexes and summary included."""

from __future__ import annotations

import io

from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from harness.mcap_writer import MessageWriter

# (channel, log time, data size): times out of order and sizes that end chunks mid-run.
message = st.tuples(st.integers(0, 2), st.integers(0, 2**40), st.integers(0, 3000))


def _write(cls: type[Writer], messages: list[tuple[int, int, int]], chunk_size: int,
           compression: CompressionType) -> bytes:
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=compression)
    w.start(profile="", library="test")
    w.add_metadata("run", {"seed": "1"})
    channels = [w.register_channel(topic=f"/t{i}", message_encoding="json", schema_id=0)
                for i in range(3)]
    for seq, (ch, t, size) in enumerate(messages):
        data = bytes((seq + k) % 251 for k in range(size))
        w.add_message(channels[ch], log_time=t, publish_time=t + 1, data=data, sequence=seq)
    w.finish()
    return out.getvalue()


def test_the_short_path_is_taken_with_this_mcap_release() -> None:
    assert MessageWriter(io.BytesIO())._fast


@settings(max_examples=60, deadline=None)
@given(st.lists(message, max_size=40), st.sampled_from([1, 500, 4096, 1 << 20]),
       st.sampled_from([CompressionType.ZSTD, CompressionType.NONE]))
def test_files_are_the_bytes_the_library_writes(messages, chunk_size, compression) -> None:
    assert (_write(MessageWriter, messages, chunk_size, compression)
            == _write(Writer, messages, chunk_size, compression))


def test_messages_read_back_in_order_with_their_fields() -> None:
    messages = [(0, 5, 10), (1, 3, 0), (0, 9, 2000), (2, 1, 7)]
    data = _write(MessageWriter, messages, 1024, CompressionType.ZSTD)
    got = [(ch.topic, m.log_time, m.publish_time, m.sequence, len(m.data))
           for _s, ch, m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=False)]
    assert got == [("/t0", 5, 6, 0, 10), ("/t1", 3, 4, 1, 0), ("/t0", 9, 10, 2, 2000),
                   ("/t2", 1, 2, 3, 7)]
