$schema: "https://json-schema.org/draft/2020-12/schema"
title: mgpipe workflow configuration
description: >
  config.yaml, optionally overridden with --configfile / --config key=VALUE. Values given on the
  command line arrive as strings; the workflow coerces them to the types below before validating.
type: object
additionalProperties: false
properties:
  datasets:
    description: dataset name → its files. Names become path parts (results/{name}.amc).
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      oneOf:
        - type: object
          description: local files
          additionalProperties: false
          required: [asf, amc]
          properties:
            asf:
              description: the skeleton (path or glob matching one file; extension case ignored)
              type: string
            amc:
              description: motions (paths or globs, extension case ignored), in order
              oneOf:
                - type: string
                - {type: array, minItems: 1, items: {type: string}}
            fps: {$ref: "#/$defs/fps"}
        - type: object
          description: >
            BVH files on one hierarchy (docs/formats.md, "BVH rigs"); each clip's frame rate is
            its Frame Time unless fps is given; the synthesized motion is also written as BVH on
            that hierarchy (results/{name}.bvh)
          additionalProperties: false
          required: [bvh]
          properties:
            bvh:
              description: motions (paths or globs, extension case ignored), in order
              oneOf:
                - type: string
                - {type: array, minItems: 1, items: {type: string}}
            fps: {$ref: "#/$defs/fps"}
            feet:
              description: >
                the two joints at the ankles, left then right (foot contacts, cleanup, metrics);
                default guessed from the names (LeftFoot, lfoot, Foot_L, L_Ankle …) and printed
              type: array
              minItems: 2
              maxItems: 2
              items: {type: string}
            meters_per_unit:
              description: >
                metres per BVH length unit; default guessed from the rest pose's height (m, cm,
                mm, inch or CMU's 0.0254/0.45 m) and printed
              type: number
              exclusiveMinimum: 0
        - type: object
          description: clips of one subject of the CMU database, fetched from cmu_mirror
          additionalProperties: false
          required: [cmu]
          properties:
            cmu:
              type: object
              additionalProperties: false
              required: [subject, trials]
              properties:
                subject: {type: integer, minimum: 1}
                trials: {type: array, minItems: 1, items: {type: integer, minimum: 1}}
            fps: {$ref: "#/$defs/fps"}
        - type: object
          description: >
            clips recorded on other skeletons (each on the one .asf beside it), retargeted onto
            this one (same bones and dofs; root translation scaled by the leg-length ratio)
          additionalProperties: false
          required: [skeleton, amc]
          properties:
            skeleton: {description: the target skeleton (path or glob matching one file), type: string}
            amc:
              description: motions (paths or globs, extension case ignored), in order
              oneOf:
                - type: string
                - {type: array, minItems: 1, items: {type: string}}
            fps: {$ref: "#/$defs/fps"}
        - type: object
          description: >
            the clips of datasets configured here (not pools), retargeted onto this skeleton as
            one graph; each clip's subject is the dataset it comes from
          additionalProperties: false
          required: [skeleton, datasets]
          properties:
            skeleton: {description: the target skeleton (path or glob matching one file), type: string}
            datasets: {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
            fps: {$ref: "#/$defs/fps"}
  datasets_dir:
    description: >
      a folder whose subfolders (one .asf and .amc files each) are datasets named after the
      subfolder; when set, `all` builds these (a batch) and `datasets:` stay buildable by name
    type: [string, "null"]
    default: null
  pool:
    description: >
      with datasets_dir: one more dataset in the batch pooling every subfolder whose clips fit one
      skeleton into one graph (subfolders that do not fit are left out, with the reason, in the
      log); each clip's subject is its subfolder
    type: object
    default: {}
    additionalProperties: false
    properties:
      enabled: {description: build the pooled dataset, type: boolean, default: false}
      name: {description: its name, $ref: "#/$defs/name", default: pooled}
      skeleton:
        description: the skeleton it plays on (default the first subfolder's .asf, by name)
        type: [string, "null"]
        default: null
  cmu_mirror:
    description: URL or local folder laid out as {subject}/{subject}.asf, {subject}/{subject}_{trial:02d}.amc
    type: string
    default: http://mocap.cs.cmu.edu/subjects
  fps:
    description: frame rate of datasets that do not give one (AMC files do not say; CMU is 120)
    $ref: "#/$defs/fps"
    default: 120
  segment:
    type: object
    default: {}
    additionalProperties: false
    properties:
      length: {description: "segment length L, frames", type: integer, minimum: 1, default: 30}
      blend: {description: "blend window Nb, frames", type: integer, minimum: 1, default: 10}
      mirror:
        description: also add each clip's left-right mirror (l*/r* bones swapped, reflected)
        type: boolean
        default: false
  distance:
    type: object
    default: {}
    additionalProperties: false
    properties:
      metric:
        description: joint_angle (normalized mean degrees per bone per frame) or pointcloud
        enum: [joint_angle, pointcloud]
        default: joint_angle
      weights:
        description: per-bone weights (bone name → weight; unnamed bones weigh 1)
        type: object
        additionalProperties: {type: number, minimum: 0}
        default: {}
      root_motion:
        description: >
          weights of the root's motion over the blend window (docs/design.md §1.2): horizontal and
          vertical velocity (m/s), turn rate (rad/s), feet (toe-base ground velocities, m/s), in
          the metric's units per feature unit (joint_angle: degrees per bone per frame per m/s or
          per rad/s; pointcloud: seconds, turn m·s/rad); an unnamed group keeps the metric's
          default (joint_angle 10, 10, 6, 0; pointcloud 0.17, 0.17, 0.1, 0); all 0: pose only
        type: object
        additionalProperties: false
        properties:
          horizontal: {type: number, minimum: 0}
          vertical: {type: number, minimum: 0}
          turn: {type: number, minimum: 0}
          feet: {type: number, minimum: 0}
        default: {}
      method:
        description: >
          dense N×N matrix, sparse (every pair under a radius, found with a k-d tree; the graph
          is the same), or auto (sparse from 3000 segments, where it is faster; docs/formats.md)
        enum: [auto, dense, sparse]
        default: auto
      shards:
        description: split the stage into this many jobs over the rows (at most 1000, mgpipe.graph.blocks.MAX_SHARDS), merged by one more job
        type: integer
        minimum: 1
        maximum: 1000
        default: 1
      keep_quantile:
        description: >
          sparse; also keep every pair under this quantile of the sampled distances (null: only
          the pairs the graph's auto threshold can choose, with graph.auto_degree and
          graph.auto_ceiling; with auto_ceiling 0 a sharded run keeps the 0.01 quantile)
        oneOf:
          - {type: number, exclusiveMinimum: 0, maximum: 1}
          - {type: "null"}
        default: null
      keep_radius:
        description: sparse; keep every pair under at least this distance (for a fixed graph.threshold)
        oneOf:
          - {type: number, minimum: 0}
          - {type: "null"}
        default: null
  graph:
    type: object
    default: {}
    additionalProperties: false
    properties:
      threshold: {$ref: "#/$defs/threshold", default: auto}
      successor_factor:
        description: natural-successor weight = factor × the largest other out-weight (the report's 7)
        type: number
        exclusiveMinimum: 0
        default: 7
      auto_degree:
        description: >
          threshold auto: at most this many transitions per segment on average (the quantile is
          lowered for big databases; 0: no cap)
        type: number
        minimum: 0
        default: 10
      auto_ceiling:
        description: >
          threshold auto: never above the larger of the quantile part and this quantile of the
          natural-successor distances d(i, i+1) (the graph keeps fewer segments instead and
          graph.json warns; 0: no ceiling)
        type: number
        minimum: 0
        maximum: 1
        default: 0.9
      prune:
        description: keep only the largest strongly connected component (no dead ends)
        type: boolean
        default: true
      contact_aware:
        description: >
          penalise transitions whose blend pairs different foot contact states
          (d' = d·(1 + 4·mismatch share), docs/formats.md)
        type: boolean
        default: false
  synthesis:
    type: object
    default: {}
    additionalProperties: false
    properties:
      frames:
        description: length of the synthesized motion, frames (at most mgpipe.synth.synthesis.MAX_FRAMES)
        type: integer
        minimum: 1
        maximum: 1000000000
        default: 2400
      seed:
        description: random seed of the walk (numpy's default_rng)
        type: integer
        minimum: 0
        maximum: 9223372036854775807
        default: 0
      foot_cleanup:
        description: >
          pin planted feet (footskate cleanup: two-bone leg IK on the skeleton's dofs,
          docs/formats.md): every contact (all), only contacts near a blend (seams: elsewhere the
          output stays the source, bit for bit), or off (the blended motion as it is); passed to
          mgpipe synthesize --foot-cleanup
        enum: [all, seams, "off"]
        default: all
      transition:
        description: >
          how a transition is smoothed over its Nb frames: the report's sinusoidal blend, or
          inertialization (the new segment plus the old one's offset at the switch, decaying;
          docs/design.md)
        enum: [blend, inertialize]
        default: blend
  studies:
    description: parameter studies, run with `snakemake -c2 results/studies/{study}/summary.tsv`
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [dataset, grid]
      properties:
        dataset: {type: string}
        description: {type: string}
        grid:
          description: values per parameter; every combination is one point (others come from the config)
          type: object
          minProperties: 1
          additionalProperties: false
          properties:
            segment.length: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
            segment.blend: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
            graph.threshold: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/threshold"}}
            graph.contact_aware: {type: array, minItems: 1, uniqueItems: true, items: {type: boolean}}
            synthesis.seed: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
            synthesis.foot_cleanup: {type: array, minItems: 1, uniqueItems: true, items: {enum: [all, seams, "off"]}}
            synthesis.transition: {type: array, minItems: 1, uniqueItems: true, items: {enum: [blend, inertialize]}}
  paths:
    description: >
      paths to follow (docs/follow.md), name → a path on the ground in metres (x right, z forward
      in the ASF's Y-up frame): {points: [[x, z], …], loop: false, length} or {shape: line|circle|
      figure8|zigzag, size, length}; frames (optional) caps the motion, which otherwise ends when
      the path is done. Targets: results/{ds}/paths/{name}.amc, results/{ds}/paths/{name}/…
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      oneOf:
        - type: object
          description: a polyline (loop closes it; length repeats a loop or cuts an open path)
          additionalProperties: false
          required: [points]
          properties:
            points:
              type: array
              minItems: 2
              items: {type: array, minItems: 2, maxItems: 2, items: {type: number}}
            loop: {type: boolean}
            length: {type: number, exclusiveMinimum: 0}
            frames: {$ref: "#/$defs/follow_frames"}
        - type: object
          description: a named shape (size = line length, circle radius, figure-eight loop radius, zigzag leg)
          additionalProperties: false
          required: [shape, size]
          properties:
            shape: {enum: [line, circle, figure8, zigzag]}
            size: {type: number, exclusiveMinimum: 0}
            length: {type: number, exclusiveMinimum: 0}
            frames: {$ref: "#/$defs/follow_frames"}
  follow:
    description: the path-following search (docs/follow.md), for every path and path study
    type: object
    default: {}
    additionalProperties: false
    properties:
      horizon: {description: "seconds of motion searched ahead", type: number, exclusiveMinimum: 0, default: 3}
      commit: {description: "seconds of the best walk kept per search (≤ horizon)", type: number, exclusiveMinimum: 0, default: 1}
      transition_cost:
        description: cost of one blended transition (m²·s, against the squared deviation integrated over time)
        type: number
        minimum: 0
        default: 0.01
      tolerance: {description: "metres: a 95th-percentile deviation above it is reported", type: number, exclusiveMinimum: 0, default: 0.5}
  path_studies:
    description: >
      path-following studies, run with `snakemake -c2 results/path_studies/{study}/summary.tsv`
      (or: path_studies); grid.path names paths from paths:
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [dataset, grid]
      properties:
        dataset: {type: string}
        description: {type: string}
        grid:
          type: object
          additionalProperties: false
          required: [path]
          properties:
            path: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/name"}}
            path.size: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
            segment.length: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
            segment.blend: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
            graph.threshold: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/threshold"}}
            follow.horizon: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
            follow.commit: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
            follow.transition_cost: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0}}
$defs:
  follow_frames:
    description: cap on the followed motion's length, frames
    type: integer
    minimum: 1
    maximum: 1000000000
  name:
    description: >
      a dataset, study or path name (a part of file paths and a target rule's name). The pattern
      ends with (?![\s\S]), the end of the string: `$` would also match before a final newline.
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_.+-]*(?![\\s\\S])"
  fps:
    type: number
    exclusiveMinimum: 0
  threshold:
    description: >
      transition threshold on the normalized distance (mean degrees per bone per frame), or
      auto (chosen from the distance distribution, so it is scale-free)
    oneOf:
      - {type: number, exclusiveMinimum: 0}
      - {const: auto}
