# mgpipe: motion graphs from ASF/AMC clips. `snakemake -c2 results/walk.amc` builds the embedded
# default dataset; `snakemake -c2 all` builds every dataset. Config keys:
# workflow/schemas/config.schema.yaml. Logic lives in the mgpipe.workflow package.

import sys

from snakemake.utils import min_version, validate

min_version("8.0")


include: "workflow/rules/common.smk"


# Snakemake's message for a config file that is not YAML names neither file nor line: check first.
checked(check_yaml_file, "config.yaml")


configfile: "config.yaml"


# --config values arrive as strings: give them the schema's types (or fail naming the key), then
# validate and fill in the schema's defaults.
checked(check_config, config, SCHEMA)
validate(config, SCHEMA_PATH)


include: "workflow/rules/datasets.smk"
include: "workflow/rules/fetch.smk"
include: "workflow/rules/motiongraph.smk"
include: "workflow/rules/synthesis.smk"
include: "workflow/rules/viewer.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/paths.smk"


report: "workflow/report/workflow.rst"


onsuccess:
    # the batch's summary: every dataset whose graph.json warns (docs/workflow.md)
    for line in graph_warnings(DATASETS.batch):
        print(f"mgpipe: warning: {line}", file=sys.stderr)


localrules:
    all,
    studies,


rule all:
    """Every dataset (with datasets_dir: the folder's datasets): motion, walk, graph, metrics."""
    default_target: True
    input:
        lambda w: batch_targets(DATASETS.batch, DATASETS.broken(DATASETS.batch), DATASETS.bvh_names),


rule studies:
    """Every parameter study's summary table and plot."""
    input:
        expand("results/studies/{study}/summary.{ext}", study=STUDIES, ext=["tsv", "png"]),


# One target per dataset, named after it: `snakemake -c2 walk`, and
# `snakemake --report results/report.html walk` for a report on that dataset alone.
for _ds in checked(rule_free_names, DATASETS.names, {r.name for r in workflow.rules}):

    rule:
        name:
            _ds
        input:
            lambda w, ds=_ds: dataset_targets([ds], DATASETS.bvh_names),
        localrule: True


# One target per configured path, named after it: `snakemake -c2 figure8` follows it on every
# dataset and writes its whole set (motion, walk, metrics, figures, animation, viewer).
for _path in checked(rule_free_names, config["paths"], {r.name for r in workflow.rules}, "path"):

    rule:
        name:
            _path
        input:
            lambda w, p=_path: [f for ds in DATASETS.names for f in path_targets(ds, p)],
        localrule: True
