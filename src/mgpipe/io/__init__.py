"""Every file mgpipe reads or writes. Imports ``mgpipe.core`` and ``mgpipe.motion``.

- ``asf`` reads the Acclaim skeleton, ``amc`` reads and writes the motion, both through
  ``textinput`` (checked text, lines, numbers: the one language they accept);
- ``h5`` is how every mgpipe HDF5 file is written and read (checksummed, checked on reading);
  ``store`` is the clip store on it (``convert``, ``write_clip``, ``read_clip``, ``describe``);
- ``bvh`` (BVH), ``graphml`` (the motion graph), ``textformat`` (fast fixed-point number text),
  ``atomic`` (outputs written safely), ``fetch`` (CMU clips from a mirror).
"""
