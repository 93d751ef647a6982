"""The motion graph: segments (nodes), transition distances (dense and sparse), and the graph
built from them. Imports ``core``, ``motion``, ``io``."""
