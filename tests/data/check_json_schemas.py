"""Validates every JSON message of an MCAP file against its embedded JSON Schema.

Independent reader: the Python `mcap` package (StreamReader) and `jsonschema`.
Usage (venv outside the repository, see make_cdr_fixtures.py):

    /work/venv-mcap/bin/pip install mcap jsonschema
    INTENT_KEEP_TRIAL=/tmp/trial.mcap cargo test --test tests log::trial_round_trip
    /work/venv-mcap/bin/python tests/data/check_json_schemas.py /tmp/trial.mcap
"""

import json
import sys

import jsonschema
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Schema


def main(path):
    schemas, channels, counts = {}, {}, {}
    with open(path, "rb") as fh:
        for record in StreamReader(fh, validate_crcs=True).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                if channel.message_encoding != "json":
                    continue
                schema = schemas[channel.schema_id]
                assert schema.encoding == "jsonschema", schema.encoding
                validator = jsonschema.validators.validator_for(json.loads(schema.data))
                validator(json.loads(schema.data)).validate(json.loads(record.data))
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for topic, n in sorted(counts.items()):
        print(f"{topic}: {n} messages valid")


if __name__ == "__main__":
    main(sys.argv[1])
