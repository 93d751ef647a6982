"""New motion from the graph: random walks, path following, blending the walk into frames,
the foot cleanup, and writing the result. Imports ``core``, ``motion``, ``io``, ``graph``.

The stages, in the order a synthesis runs them (``synthesis`` runs them end to end):

- ``walkgraph``: the GraphML graph loaded and checked against its segments (``WalkGraph``)
- ``walk``: the seeded random walk (``walk_steps`` in batches, ``plan_walk`` whole)
- ``follow`` (with ``tracks``, ``ground_path``): a walk planned to follow a path on the ground
- ``assembly``: a walk as output frames, a ``blend.TRANSITIONS`` method at each seam
- ``footskate``: planted feet pinned (``CleanupParams``; ``StreamCleanup`` for chunks)
- ``writer``: the AMC/BVH file and ``path.tsv`` (format: ``io.pathtable``), atomically
- ``synthesis``: ``synthesize``/``clean_synthesis`` in memory, ``write_synthesis`` streamed
- ``steer``: live steering, the follow search replanned from the last committed step
- ``live``: a steered motion's frames made as its steps are committed (``LiveSession``)
"""
