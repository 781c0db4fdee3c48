"""Read a wildtwin recording with the reference Python MCAP reader.

    python3 tests/python/check_recording.py RECORDING.mcap

Validates every CRC (chunks, data and summary sections, attachments),
decodes every message with its protobuf schema (the FileDescriptorSet in
the file), and prints a JSON summary on stdout: messages per topic, the
field names present in each topic's messages, metadata, attachments.
Exits non-zero on any failure.
"""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    topics = {}
    fields = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise SystemExit(f"{path}: no summary section with statistics")
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            if schema.encoding != "protobuf" or channel.message_encoding != "protobuf":
                raise SystemExit(f"{channel.topic}: not protobuf")
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            # every field any message of the topic has (a truth message
            # carries only the wheels near the site), in order of meeting
            names = fields.setdefault(channel.topic, [])
            for d, _ in decoded.ListFields():
                if d.name not in names:
                    names.append(d.name)
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: len(a.data) for a in reader.iter_attachments()}
    counted = sum(topics.values())
    if counted != summary.statistics.message_count:
        raise SystemExit(f"decoded {counted} messages, the statistics say {summary.statistics.message_count}")
    print(json.dumps({
        "topics": topics,
        "fields": fields,
        "messages": counted,
        "metadata": metadata,
        "attachments": attachments,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
