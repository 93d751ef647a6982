"""mgpipe: motion graphs from Acclaim ASF/AMC motion capture."""

__version__ = "0.1.0"
