"""Message types that are not installed, decoded from the ros2msg schema a file embeds.

An MCAP channel's ``ros2msg`` schema carries the ``.msg`` text of its type followed by those of
every type it uses (each after a line of ``=`` and ``MSG: pkg/Type``). rosbags' type system parses
that text (rosbags.typesys.get_types_from_msg) into a typestore of its own, one per schema, so that
files defining a type differently never clash, and its CDR deserializer decodes the messages into
rosbags' message dataclasses (fields named as in the ``.msg``). rosbags is imported by the first such schema.
"""

from velkin_core.errors import VelkinError

from .cdr_types import CdrError


def schema_decoder(type_name, definition):
    """decode(CDR bytes) -> rosbags message of ``type_name`` from its ros2msg ``definition`` text.

    A definition that does not parse raises VelkinError; bytes that do not parse raise CdrError.
    """
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

    try:
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(definition, type_name))
    except (TypesysError, ValueError) as e:
        raise VelkinError(f"the embedded ros2msg schema of {type_name} does not parse: {e}") from None

    def decode(data):
        try:
            return store.deserialize_cdr(bytes(data), type_name)
        except SerdeError as e:
            raise CdrError(str(e)) from None

    return decode
