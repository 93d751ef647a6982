"""The motion graph: segments (nodes), transition distances (dense and sparse), and the graph
built from them. Imports ``core``, ``motion``, ``io``.

In the order of the pipeline (each module imports only those above it):

- ``segments``: clips cut into segments, the segments file.
- ``metrics``: the distance metrics on blend windows, a registry with one module each.
- ``plan``: a metric's features for a segments file and its kernels (``DistancePlan``).
- ``blocks``: row blocks on worker threads, shards, progress bars.
- ``sparse_layout``, ``distances_file``: the distances file — its csr arrays; its header, values,
  sample rows, and opening either layout.
- ``weights`` (rules 2–3, pruning: imported by the sparse radius too), ``threshold_cap`` (the
  auto threshold's parameters and the largest threshold it can choose).
- ``distance``: the dense stage (the whole matrix); ``sparse_radius`` (how far the sparse stage
  searches: what the graph's auto can choose); ``sparse``: the sparse stage (the pairs under that
  radius, by pivots and a k-d tree); ``merge``: shards joined into one file.
- ``edges`` (rule 1), ``threshold`` (the auto threshold),
  ``health`` (the walk's blended share and the warnings), ``build`` (``build_graph``: the steps
  together), ``graph_file`` (GraphML + JSON written).
"""
