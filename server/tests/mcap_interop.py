"""Reads a swarmdeck recording with Foxglove's Python `mcap` package and prints, as JSON,
what it saw: per topic the message count, schema name and encodings, and checks of the
payloads (every message is JSON; /poses has PosesInFrame's fields; log times are ascending
per topic). Run by server/tests/mcap_interop.rs with the path as its argument.

With `--unfinished` first, the file is one a writer left without its summary (it crashed):
the script reads it linearly with `NonSeekingReader`, stops at the first error and prints the
messages it got before it and the error."""

import json
import sys

from mcap.reader import NonSeekingReader, make_reader


def unfinished(path):
    topics = {}
    error = None
    with open(path, "rb") as f:
        try:
            for _schema, channel, _message in NonSeekingReader(f).iter_messages(
                log_time_order=False
            ):
                topics[channel.topic] = topics.get(channel.topic, 0) + 1
        except Exception as e:  # noqa: BLE001 - the point is where it stops
            error = f"{type(e).__name__}: {e}"
    print(json.dumps({"topics": topics, "error": error}))


def main(path):
    topics = {}
    problems = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            t = topics.setdefault(
                channel.topic,
                {
                    "count": 0,
                    "schema_name": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                    "first_log_time_ns": message.log_time,
                    "last_log_time_ns": message.log_time,
                },
            )
            t["count"] += 1
            if message.log_time < t["last_log_time_ns"]:
                problems.append(f"{channel.topic}: log time goes back")
            t["last_log_time_ns"] = message.log_time
            try:
                body = json.loads(message.data)
            except ValueError as e:
                problems.append(f"{channel.topic}: not JSON: {e}")
                continue
            if channel.topic == "/poses":
                ts = body["timestamp"]
                if ts["sec"] * 1_000_000_000 + ts["nsec"] != message.log_time:
                    problems.append("/poses: timestamp is not the log time")
                if body["frame_id"] != "world":
                    problems.append("/poses: frame_id is not world")
                for p in body["poses"]:
                    if set(p["position"]) != {"x", "y", "z"}:
                        problems.append("/poses: bad position")
                    if set(p["orientation"]) != {"x", "y", "z", "w"}:
                        problems.append("/poses: bad orientation")
            if channel.topic == "/telemetry":
                if round(body["t_s"] * 1e9) != message.log_time:
                    problems.append("/telemetry: log time is not t_s")
        schemas_ok = all(
            json.loads(s.data) is not None for s in summary.schemas.values()
        ) if summary else False
        out = {
            "library": header.library,
            "topics": topics,
            "message_count": summary.statistics.message_count if summary and summary.statistics else None,
            "chunks": len(summary.chunk_indexes) if summary else None,
            "schemas_are_json": schemas_ok,
            "problems": problems,
        }
    print(json.dumps(out))


if __name__ == "__main__":
    if sys.argv[1] == "--unfinished":
        unfinished(sys.argv[2])
    else:
        main(sys.argv[1])
