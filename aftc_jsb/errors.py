"""The one exception type users see: a clear, one-line message naming the cause."""


class AftcError(Exception):
    """Bad input or an impossible request; the CLI prints it on one line and exits 2."""
