"""lcm-logger's log files, read without LCM's own Python module (Debian 12 has none).

The format (LCM's event log): every event is
    sync word 0xEDA1DA01, event number i64, timestamp [us] i64, channel length i32,
    data length i32, channel bytes, data bytes
all big-endian. The names follow lcm-python's EventLog so scripts carry over:

    for event in tdm.EventLog("run.lcmlog"):
        if event.channel.startswith("TDM_STATS_"):
            stats = tdm.lcmtypes.lcmt_node_stats.decode(event.data)

tdm's messages carry a signature trailer after their LCM encoding; the generated decoders
read their fields and ignore it. A truncated last event (a logger that was killed) ends the
iteration; anything else that is not an event raises ValueError naming the offset.
"""
import struct

_SYNC = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")
_MAX_CHANNEL = 256
_MAX_DATA = 1 << 28  # LCM's own message size limit


class Event:
    __slots__ = ["eventnum", "timestamp", "channel", "data"]

    def __init__(self, eventnum, timestamp, channel, data):
        self.eventnum, self.timestamp, self.channel, self.data = eventnum, timestamp, channel, data

    def __repr__(self):
        return "Event(%d, %d, %r, %d bytes)" % (self.eventnum, self.timestamp, self.channel, len(self.data))


class EventLog:
    def __init__(self, path, mode="r"):
        if mode != "r":
            raise ValueError("EventLog: mode %r (only 'r': tdm reads logs, lcm-logger writes them)" % mode)
        self._file = open(path, "rb")

    def __iter__(self):
        return self

    def __next__(self):
        event = self.read_next_event()
        if event is None:
            raise StopIteration
        return event

    def read_next_event(self):
        offset = self._file.tell()
        header = self._file.read(_HEADER.size)
        if len(header) < _HEADER.size:
            return None
        sync, eventnum, timestamp, channel_len, data_len = _HEADER.unpack(header)
        if sync != _SYNC:
            raise ValueError("EventLog: no event at offset %d (sync 0x%08X, expected 0x%08X)" % (offset, sync, _SYNC))
        if channel_len > _MAX_CHANNEL or data_len > _MAX_DATA:
            raise ValueError("EventLog: event at offset %d has channel length %d and data length %d (expected "
                             "at most %d and %d)" % (offset, channel_len, data_len, _MAX_CHANNEL, _MAX_DATA))
        channel = self._file.read(channel_len)
        data = self._file.read(data_len)
        if len(channel) < channel_len or len(data) < data_len:
            return None
        return Event(eventnum, timestamp, channel.decode("ascii", "replace"), data)

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
