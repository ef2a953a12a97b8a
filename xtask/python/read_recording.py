"""Reads an fmc recording with Foxglove's Python `mcap` reader (not fmc's code) and checks
what docs/recording.md promises: the topics, JSON-schema channels, JSON messages whose keys
their schemas name, increasing log times, one end-of-run message. Prints a JSON summary.

Usage: python read_recording.py FILE.mcap
"""

import json
import sys

from mcap.reader import make_reader

EXPECTED = ["/fmc/wrench", "/fmc/pose", "/fmc/twist", "/fmc/joints", "/fmc/control", "/fmc/loop", "/fmc/run"]


def main(path):
    counts, schemas, last_time, problems = {}, {}, {}, []
    end = None
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            problems.append("no summary section")
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            if schema is None or schema.encoding != "jsonschema" or channel.message_encoding != "json":
                problems.append(f"{topic}: not a JSON-schema channel")
                continue
            props = json.loads(schema.data)["properties"]
            schemas[topic] = schema.name
            body = json.loads(message.data)
            for key in body:
                if key not in props:
                    problems.append(f"{topic}: key {key} not in schema {schema.name}")
            if message.log_time < last_time.get(topic, 0):
                problems.append(f"{topic}: log time goes back")
            last_time[topic] = message.log_time
            if topic == "/fmc/run":
                end = body
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    for t in EXPECTED:
        if counts.get(t, 0) == 0:
            problems.append(f"{t}: no messages")
    if end is None:
        problems.append("no end-of-run message")
    elif end["cycles"] != counts.get("/fmc/wrench", 0):
        problems.append(f"end says {end['cycles']} cycles, /fmc/wrench has {counts.get('/fmc/wrench', 0)}")
    print(json.dumps({"counts": counts, "schemas": schemas, "end": end, "metadata": metadata, "problems": problems}))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
