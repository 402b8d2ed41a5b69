"""A standalone JAUS RA 3.3 codec and UDP framing. Imports nothing of ipd.

Public API (documented in docs/jaus_codec.md): :class:`Address`, :class:`Header`, one frozen
dataclass per message (see :mod:`jaus_codec.messages`), :func:`decode`, :func:`encode`, :func:`pack`,
:func:`to_json` / :func:`from_json`, and :mod:`jaus_codec.framing` (OPC/JUDP/raw UDP, large messages).
"""

from jaus_codec import dynamic as _dynamic
from jaus_codec.codec import decode, decode_header, decode_message, encode, encode_data, pack
from jaus_codec.dynamic import *  # noqa: F403  (dynamic configuration and events)
from jaus_codec.errors import (
    DataLengthError,
    DecodeError,
    EncodeError,
    FragmentError,
    FramingError,
    InvalidFieldError,
    LengthMismatchError,
    TruncatedError,
    UnsupportedVersionError,
)
from jaus_codec.fields import TimeStamp
from jaus_codec.header import HEADER_SIZE, MAX_DATA_SIZE, Address, Header
from jaus_codec.messages import *  # noqa: F403  (every message class)
from jaus_codec.messages import BY_NAME, REGISTRY, Message, Unknown

__all__ = [
    "BY_NAME",
    "HEADER_SIZE",
    "MAX_DATA_SIZE",
    "REGISTRY",
    "Address",
    "DataLengthError",
    "DecodeError",
    "EncodeError",
    "FragmentError",
    "FramingError",
    "Header",
    "InvalidFieldError",
    "LengthMismatchError",
    "Message",
    "TimeStamp",
    "TruncatedError",
    "Unknown",
    "UnsupportedVersionError",
    "decode",
    "decode_header",
    "decode_message",
    "encode",
    "encode_data",
    "pack",
    *sorted(BY_NAME),
    *(name for name in _dynamic.__all__ if name not in BY_NAME),
]

from jaus_codec import framing
from jaus_codec.jsonform import from_json, to_json

__all__ += ["framing", "from_json", "to_json"]
