"""The one exception type users see: a clear, one-line message naming the cause."""


class AftcError(ValueError):
    """Bad input or an impossible request; the CLI prints it on one line and exits 2.

    A subclass of :class:`ValueError`, so code that catches bad values catches it too.
    """


class OutputError(AftcError):
    """Finished work whose files could not be written (a full disk, a folder that went away):
    one line naming the path; the previous files there are kept. The CLI exits 1: the input
    was good, the work was done, its outputs are not all there."""
