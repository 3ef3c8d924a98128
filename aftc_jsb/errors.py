"""The one exception type users see: a clear, one-line message naming the cause."""


class AftcError(ValueError):
    """Bad input or an impossible request; the CLI prints it on one line and exits 2.

    A subclass of :class:`ValueError`, so code that catches bad values catches it too.
    """
