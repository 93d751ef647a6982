# mgpipe workflow configuration. Every key is described in workflow/schemas/config.schema.yaml;
# override any of them on the command line, e.g. --config synthesis='{seed: 3}'.

# Datasets: name → local files {asf, amc: [paths or globs]} or a CMU subject {cmu: {subject, trials}}.
# Extension case is ignored (walker.ASF, *.AMC). Optional per dataset: fps (default: fps below).
datasets:
  walk:                 # the default: CMU subject 16, walking (fetched from cmu_mirror)
    cmu: {subject: 16, trials: [11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 31, 32, 47, 58]}
  walker_fwd3:          # the three clips the seed report asks testers to use (offline)
    asf: ../shared/data/walker_fwd3/walker.asf
    amc: [../shared/data/walker_fwd3/*.amc]
  walker_back_side:     # same skeleton: walking backwards and sideways (offline)
    asf: ../shared/data/walker_back_side/walker.asf
    amc: [../shared/data/walker_back_side/*.amc]

# A folder of datasets, one per subfolder (one .asf and its .amc files). When set, `all` builds
# these instead of the datasets above (a batch), e.g. --config datasets_dir=../shared/data/cmu_multi_subject
datasets_dir: null

# Where CMU datasets come from: the CMU site, or any URL or local folder with the same layout
# ({subject}/{subject}.asf, {subject}/{subject}_{trial:02d}.amc).
cmu_mirror: http://mocap.cs.cmu.edu/subjects

fps: 120                # AMC files do not store a frame rate; CMU captures at 120 fps

segment:
  length: 30            # L: frames per segment (graph node)
  blend: 10             # Nb: frames blended at a transition

distance:
  metric: joint_angle   # normalized: mean degrees per bone per frame (scale-free)
  weights: {}           # per-bone weights, e.g. {lfemur: 2, rfemur: 2}

graph:
  threshold: auto       # or a number in the metric's units (mean degrees per bone per frame)
  successor_factor: 7   # natural successor weight = 7 × the largest other out-weight (the seed's 7)
  prune: true           # keep the largest strongly connected component: no dead ends

synthesis:
  frames: 2400          # 20 s at 120 fps
  seed: 0

# Parameter studies: `snakemake -c2 results/studies/{study}/summary.tsv`. A grid over any of
# segment.length, segment.blend, graph.threshold, synthesis.seed; other values come from above.
# The two below measure the seed report's two observations on the walker_fwd3 clips.
studies:
  blend_window:
    dataset: walker_fwd3
    description: >
      a short blending window makes transitions abrupt unless the threshold is adjusted
    grid:
      segment.blend: [2, 5, 10, 15]
      graph.threshold: [auto, 4, 8]
      synthesis.seed: [0, 1, 2]
  segment_length:
    dataset: walker_fwd3
    description: >
      longer segments match more easily but waste more frames on blending and give fewer nodes:
      smoother but less diverse motion
    grid:
      segment.length: [15, 30, 60, 120, 240]
      synthesis.seed: [0, 1, 2]
