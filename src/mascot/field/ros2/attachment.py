"""The attachment rmw_zenoh puts on every sample of a topic.

``rmw_zenoh_cpp/src/detail/attachment_helpers.cpp`` (``AttachmentData::
serialize_to_zbytes``) writes, with Zenoh's serializer: the publisher's sequence number
(``int64``), the source time stamp (``int64``, ns since the epoch) and the publisher's GID
(``std::array<uint8_t, 16>``, a sequence: its length, then the bytes). Zenoh writes an
integer in little-endian order and a sequence's length as a LEB128 varint, one byte for
16, so the attachment is 33 bytes::

    seq (8, LE) | stamp_ns (8, LE) | 0x10 | gid (16)

rmw_zenoh derives a GID from the entity's liveliness token (an XXH3-128 hash of it);
:func:`gid_of` derives one the same way with BLAKE2b (the standard library has no XXH3):
16 bytes that name the entity and stay the same for the same token, which is all a
receiver does with them (it compares GIDs).
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

__all__ = ["GID_SIZE", "Attachment", "AttachmentError", "gid_of"]

GID_SIZE = 16
"""``RMW_GID_STORAGE_SIZE``."""
_HEAD = struct.Struct("<qqB")


class AttachmentError(ValueError):
    """Bytes that are not an rmw_zenoh attachment."""


@dataclass(frozen=True)
class Attachment:
    """One sample's attachment.

    Attributes
    ----------
    seq
        The publisher's sequence number (1 for its first sample).
    stamp_ns
        The source time stamp (ns since the epoch).
    gid
        The publisher's GID (16 bytes).
    """

    seq: int
    stamp_ns: int
    gid: bytes

    def to_bytes(self) -> bytes:
        """The 33 bytes rmw_zenoh writes."""
        if len(self.gid) != GID_SIZE:
            raise AttachmentError(f"a GID has {GID_SIZE} bytes, got {len(self.gid)}")
        return _HEAD.pack(self.seq, self.stamp_ns, GID_SIZE) + bytes(self.gid)

    @classmethod
    def from_bytes(cls, data: bytes) -> Attachment:
        """Read an attachment.

        Parameters
        ----------
        data
            The sample's attachment bytes.

        Raises
        ------
        AttachmentError
            Not 33 bytes, or a GID length other than 16.
        """
        if len(data) != _HEAD.size + GID_SIZE:
            raise AttachmentError(
                f"an attachment has {_HEAD.size + GID_SIZE} bytes, got {len(data)}"
            )
        seq, stamp, n = _HEAD.unpack_from(data)
        if n != GID_SIZE:
            raise AttachmentError(f"GID length {n}, expected {GID_SIZE}")
        return cls(seq, stamp, bytes(data[_HEAD.size :]))


def gid_of(token: str) -> bytes:
    """A 16-byte GID for the entity whose liveliness token is ``token``.

    Parameters
    ----------
    token
        The entity's liveliness token.
    """
    return hashlib.blake2b(token.encode(), digest_size=GID_SIZE).digest()
