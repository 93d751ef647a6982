"""Every file mgpipe reads or writes: ASF/AMC, BVH, the HDF5 stores, GraphML, text tables, atomic
writes, the CMU fetch. Imports ``mgpipe.core`` and ``mgpipe.motion``."""
