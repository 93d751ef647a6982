# The datasets that live beside the repository in ../shared/data (not shipped: their licences
# are unknown or they are large), for tests, benchmarks and studies that need them:
#   snakemake -c2 results/walker_fwd3.amc --configfile tests/config/shared.yaml
# (targets before --configfile: it takes every word after it as a file)
# Given with --configfile it extends config.yaml (when run in the repository: snakemake reads
# both); it names the embedded walk too, so it also works alone (snakemake -d DIR).
datasets:
  walk:
    asf: data/walk/16.asf
    amc: [data/walk/*.amc]
  walker_fwd3:          # the three clips the report asks testers to use
    asf: ../shared/data/walker_fwd3/walker.asf
    amc: [../shared/data/walker_fwd3/*.amc]
  walker_back_side:     # same skeleton: walking backwards and sideways
    asf: ../shared/data/walker_back_side/walker.asf
    amc: [../shared/data/walker_back_side/*.amc]
studies:
  blend_window_walker:
    dataset: walker_fwd3
    grid:
      segment.blend: [2, 5, 10, 15]
      graph.threshold: [auto, 4, 8]
      synthesis.seed: [0, 1, 2]
  segment_length_walker:
    dataset: walker_fwd3
    grid:
      segment.length: [15, 30, 60, 120, 240]
      synthesis.seed: [0, 1, 2]
