"""Live feedback: the suggestion streamed, sample by sample, to a display or a haptic device.

- :mod:`~surgpath.feedback.sources`: where samples come from (trajectory replay, JSON lines).
- :mod:`~surgpath.feedback.stream`: the message schema, the online engine and the streamer.
- :mod:`~surgpath.feedback.sinks`: where messages go (stdout, file, UDP, TCP server).
"""

from surgpath.feedback.sinks import (
    FileSink,
    MemorySink,
    Sink,
    TcpServerSink,
    TextStreamSink,
    UdpSink,
    parse_host_port,
)
from surgpath.feedback.sources import JsonLinesSource, ReplaySource, Sample, parse_sample_line
from surgpath.feedback.stream import (
    HAPTIC_KEYS,
    MESSAGE_VERSION,
    SAMPLE_KEYS,
    StreamConfig,
    StreamSummary,
    SuggestionEngine,
    SuggestionState,
    build_message,
    haptic_ticks,
    run_stream,
)

__all__ = [
    "HAPTIC_KEYS",
    "MESSAGE_VERSION",
    "SAMPLE_KEYS",
    "FileSink",
    "JsonLinesSource",
    "MemorySink",
    "ReplaySource",
    "Sample",
    "Sink",
    "StreamConfig",
    "StreamSummary",
    "SuggestionEngine",
    "SuggestionState",
    "TcpServerSink",
    "TextStreamSink",
    "UdpSink",
    "build_message",
    "haptic_ticks",
    "parse_host_port",
    "parse_sample_line",
    "run_stream",
]
