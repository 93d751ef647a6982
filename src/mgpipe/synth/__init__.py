"""New motion from the graph: random walks, path following, blending the walk into frames,
the foot cleanup, and writing the result. Imports ``core``, ``motion``, ``io``, ``graph``."""
