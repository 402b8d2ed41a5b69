"""Errors of the codec: decoding raises only subclasses of :class:`DecodeError`.

Strict decoding (issue 2): a wrong length, a data size that disagrees with the buffer, an enumerated
field with an undefined value, an unsupported version each raise their own subclass, so a caller can
count them apart; ``except DecodeError`` catches them all.
"""

from __future__ import annotations


class DecodeError(ValueError):
    """Base of everything :func:`jaus_codec.decode` and the framing/reassembly code may raise."""


class TruncatedError(DecodeError):
    """Fewer bytes than a JAUS header (16) or than the fields a message announces."""


class LengthMismatchError(DecodeError):
    """The header's data size disagrees with the bytes that follow it."""


class DataLengthError(DecodeError):
    """The data buffer has the wrong length for the message (and its presence vector)."""


class UnsupportedVersionError(DecodeError):
    """Message properties carry a version other than 2 (JAUS RA 3.2/3.3)."""


class InvalidFieldError(DecodeError):
    """An enumerated field (or the header's data flag) holds a value the specification leaves undefined."""


class FragmentError(DecodeError):
    """A packet of a large message (data flag != 0) given to :func:`decode`: use ``framing.Reassembler``."""


class FramingError(DecodeError):
    """A datagram that holds no JAUS message (e.g. an OPC prefix with nothing after it)."""


class EncodeError(ValueError):
    """A message or header that cannot be put on the wire (wrong type, out of range, NaN, too long)."""
