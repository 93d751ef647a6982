"""Data types and checks every layer shares: the skeleton and motion of a clip, a converted
clip, the error type, value checks, BLAS threading. Imports nothing else of mgpipe."""
