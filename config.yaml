# mgpipe workflow configuration. Every key is described in workflow/schemas/config.schema.yaml;
# override any of them on the command line, e.g. --config synthesis='{seed: 3}', or give a whole
# other file with --configfile (it extends this one: its keys add to or override these; unset
# keys take the schema's defaults).
# Relative paths resolve against the working directory (the repository, or snakemake -d DIR).

# Datasets: name → local files {asf, amc: [paths or globs]} or a CMU subject {cmu: {subject, trials}}.
# Extension case is ignored (walker.ASF, *.AMC). Optional per dataset: fps (default: fps below).
datasets:
  walk:                 # embedded: CMU subject 16, 16 walks (straight, veers, 90° turns), offline
    asf: data/walk/16.asf
    amc: [data/walk/*.amc]
  # A CMU subject, downloaded once from cmu_mirror into resources/cmu/:
  # run16: {cmu: {subject: 16, trials: [35, 36]}}
  # A folder of your own clips (one skeleton):
  # mine: {asf: /path/to/skeleton.asf, amc: [/path/to/clips/*.amc], fps: 120}
  # Clips of many CMU subjects on one skeleton (each AMC on the .asf beside it), or datasets above:
  # many: {skeleton: data/walk/16.asf, amc: [/path/to/cmu/*/*.amc]}
  # both: {skeleton: data/walk/16.asf, datasets: [walk, run16]}

# A folder of datasets, one per subfolder (one .asf and its .amc files). When set, `all` builds
# these instead of the datasets above (a batch), e.g. --config datasets_dir=/path/to/cmu_subjects
datasets_dir: null
pool:                   # with datasets_dir: also one graph of every subfolder that fits one skeleton
  enabled: false
  name: pooled
  skeleton: null        # default: the first subfolder's .asf

# Where CMU datasets come from: the CMU site, or any URL or local folder with the same layout
# ({subject}/{subject}.asf, {subject}/{subject}_{trial:02d}.amc).
cmu_mirror: http://mocap.cs.cmu.edu/subjects

fps: 120                # AMC files do not store a frame rate; CMU captures at 120 fps

segment:
  length: 30            # L: frames per segment (graph node)
  blend: 10             # Nb: frames blended at a transition
  mirror: false         # also each clip's left-right mirror (l*/r* bones swapped)

distance:
  metric: joint_angle   # normalized: mean degrees per bone per frame (scale-free)
  weights: {}           # per-bone weights, e.g. {lfemur: 2, rfemur: 2}
  method: auto          # dense N×N, or sparse (pairs under a radius; same graph); auto: sparse from N = 3000
  shards: 1             # jobs over the rows (each its own cluster job), merged by one more
  keep_quantile: null   # sparse: also keep pairs under this quantile (default: what graph's auto needs)
  keep_radius: null     # sparse: ... and under at least this distance (for a fixed threshold)

graph:
  threshold: auto       # or a number in the metric's units (mean degrees per bone per frame)
  successor_factor: 7   # natural successor weight = 7 × the largest other out-weight (the report's 7)
  auto_degree: 10       # threshold auto: at most 10 transitions per segment (big databases)
  prune: true           # keep the largest strongly connected component: no dead ends
  contact_aware: false  # penalise blends pairing a planted foot with a swinging one (docs/formats.md)

synthesis:
  frames: 2400          # 20 s at 120 fps
  seed: 0
  foot_cleanup: all     # pin planted feet (two-bone leg IK on the skeleton's own dofs): all, seams, off
  transition: blend     # or inertialize: the new segment plus the old one's decaying offset

# Parameter studies: `snakemake -c2 results/studies/{study}/summary.tsv` (or: studies). A grid
# over any of segment.length, segment.blend, graph.threshold, graph.contact_aware, synthesis.seed,
# synthesis.foot_cleanup (e.g. [all, "off"]), synthesis.transition; other values come from above.
# The two below measure the report's two observations on the embedded walks.
studies:
  blend_window:
    dataset: walk
    description: >
      a short blending window makes transitions abrupt unless the threshold is adjusted
    grid:
      segment.blend: [2, 5, 10, 15]
      graph.threshold: [auto, 4, 8]
      synthesis.seed: [0, 1, 2]
  segment_length:
    dataset: walk
    description: >
      longer segments match more easily but waste more frames on blending and give fewer nodes:
      smoother but less diverse motion
    grid:
      segment.length: [15, 30, 60, 120, 240]
      synthesis.seed: [0, 1, 2]

# Path following (docs/follow.md): name → a path on the ground in metres (x right, z forward):
# {points: [[x, z], …], loop: false} or {shape: line|circle|figure8|zigzag, size, length}, and
# optionally frames (a cap; by default the motion ends when the path is done).
# `snakemake -c2 figure8` (a target per path; or: paths, every path) follows it on every dataset
# and writes results/{ds}/paths/figure8.amc, and under results/{ds}/paths/figure8/ its path.tsv,
# metrics.json, figures, animation and viewer; results/walk/paths/figure8.amc is the motion alone.
paths:
  figure8: {shape: figure8, size: 3, length: 400, frames: 7200}  # two 3 m circles, 60 s
  line: {shape: line, size: 40}
  zigzag: {shape: zigzag, size: 5, length: 40}                   # 90° corners every 5 m

follow:
  horizon: 3            # seconds of motion searched ahead
  commit: 1             # seconds of the best walk kept per search
  transition_cost: 0.01 # per blended transition, m²·s: fewer seams for a little deviation
  tolerance: 0.5        # metres: a 95th-percentile deviation above it is reported

# Path studies: `snakemake -c2 results/path_studies/{study}/summary.tsv` (or: path_studies). A
# grid over path (names above), path.size, segment.length, segment.blend, graph.threshold,
# follow.horizon, follow.commit, follow.transition_cost.
path_studies:
  turning_radius:
    dataset: walk
    description: how tight a figure eight the clips can walk, and how far ahead the search must look
    grid:
      path: [figure8]
      path.size: [1, 1.5, 2, 3, 5]
      follow.horizon: [1.5, 3]
  connectivity:
    dataset: walk
    description: more transitions (a higher threshold) give the search more ways to turn
    grid:
      path: [zigzag, figure8]
      graph.threshold: [auto, 4, 8]
