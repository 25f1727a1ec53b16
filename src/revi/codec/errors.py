"""Errors of the codec layer: one clear line naming the input and what is wrong."""


class CodecError(ValueError):
    """Frames, videos or bitstreams that cannot be encoded, decoded or compared."""
