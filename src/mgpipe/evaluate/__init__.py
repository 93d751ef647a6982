"""Quality measures of synthesized motion against its sources (``mgpipe metrics``). Imports
everything below it (``core`` … ``synth``)."""
