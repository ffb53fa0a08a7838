"""Decode Foxglove protobuf messages with the schema they were advertised or recorded with.

The schema data is a ``FileDescriptorSet``; decoding with it (rather than with classes of our
own) checks that what a viewer receives is self-describing.
"""

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


def protobuf_class(schema_name: str, schema_data: bytes) -> type:
    """Return the message class that ``schema_data`` describes for ``schema_name``."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decode(schema_name: str, schema_data: bytes, data: bytes):
    """Decode one message."""
    return protobuf_class(schema_name, schema_data).FromString(data)
