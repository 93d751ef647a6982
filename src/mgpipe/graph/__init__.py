"""The motion graph: segments (nodes), transition distances (dense and sparse), and the graph
built from them. Imports ``core``, ``motion``, ``io``.

In the order of the pipeline (each module imports only those above it):

- ``segments``: clips cut into segments, the segments file.
- ``metrics``: the distance metrics on blend windows, a registry with one module each.
- ``plan``: a metric's features for a segments file and its kernels (``DistancePlan``).
- ``blocks``: row blocks on worker threads, shards, progress bars.
- ``sparse_layout``, ``distances_file``: the distances file — its csr arrays; its header, values,
  sample rows, and opening either layout.
- ``distance``: the dense stage (the whole matrix); ``sparse``: the sparse stage (the pairs
  under a radius, by pivots and a k-d tree); ``merge``: shards joined into one file.
- ``edges`` (rule 1), ``weights`` (rules 2–3, pruning), ``threshold`` (the auto threshold),
  ``health`` (the walk's blended share and the warnings), ``build`` (``build_graph``: the steps
  together), ``graph_file`` (GraphML + JSON written).
"""
