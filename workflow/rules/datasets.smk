# Datasets and studies: names from the config now, files only when a target needs them.

checked(check_segment_params, config["segment"]["length"], config["segment"]["blend"], "segment")
DATASETS = checked(Datasets, config, name_pattern(SCHEMA))
STUDIES = checked(load_studies, config, DATASETS)
# Where CMU files come from. Deliberately not a rule parameter: a mirror is a location, not an
# input of the result, so switching mirrors (say, to a local copy) must not refetch and recompute.
CMU_MIRROR = config["cmu_mirror"]


wildcard_constraints:
    ds=name_wildcard(SCHEMA),
    clip=r"[^/]+",
    subject=r"\d+",
    trial=r"\d+",
    study=r"[^/]+",
    segment_length=r"[^/]+",
    segment_blend=r"[^/]+",
    graph_threshold=r"[^/]+",
    synthesis_seed=r"[^/]+",


rule dataset_error:
    """A dataset that cannot be built: fails with its one-line reason (see batch_targets)."""
    output:
        "results/{ds}/dataset-error",
    log:
        "logs/{ds}/dataset-error.log",
    localrule: True
    conda:
        "../envs/mgpipe.yaml"
    params:
        message=lambda w: str(DATASETS.broken([w.ds]).get(w.ds, "")),
    shell:
        "echo {params.message:q} | tee {log:q} >&2; exit 1"
