"""Decodes an MCAP file with the reference ROS 2 decoder (mcap_ros2) and prints it as JSON.

An independent check of copre's recordings: `recording.rs` writes a file, runs this script on
it and compares what the official decoder sees with what it wrote.

Usage: python3 decode_ros2.py FILE.mcap
Prints {"profile", "library", "metadata": {name: {k: v}}, "channels": {topic: {"schema",
"schema_encoding", "message_encoding"}}, "messages": {topic: [{"log_time", "publish_time",
"msg"}]}}. Floats are written as the hex string of their IEEE-754 bits ("0x3ff0000000000000"
for 1.0) so that the comparison is exact. Exit code 3 if the mcap or mcap_ros2 modules are
missing.
"""

import json
import struct
import sys

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
except ImportError as e:  # reported to the Rust test, which decides whether to skip
    print(f"missing python module: {e}", file=sys.stderr)
    sys.exit(3)


def plain(value):
    """Turns a decoded ROS 2 message (dynamic classes with __slots__) into JSON values."""
    if hasattr(value, "__slots__"):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, float):
        return "0x%016x" % struct.unpack("<Q", struct.pack("<d", value))[0]
    return value


def main(path):
    out = {"metadata": {}, "channels": {}, "messages": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out["profile"] = header.profile
        out["library"] = header.library
        for record in reader.iter_metadata():
            out["metadata"][record.name] = dict(record.metadata)
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out["channels"][channel.topic] = {
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": channel.message_encoding,
            }
            out["messages"].setdefault(channel.topic, []).append(
                {
                    "log_time": message.log_time,
                    "publish_time": message.publish_time,
                    "msg": plain(decoded),
                }
            )
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
