# Parameter studies: the pipeline's own rules, run once per grid point of a Paramspace. A point's
# directory nests the stages' parameters in pipeline order, so two points that differ only in a
# later parameter (the seed, say) share the cached segments, distances and graph. Each rule keeps
# the params (and dataset inputs) of the rule it uses: stage_options and job_dataset read the
# point and the study from the wildcards.

STUDY = "results/studies/{study}"
SEGMENTS_DIR = f"{STUDY}/{STAGE_DIRS['segments']}"
GRAPH_DIR = f"{STUDY}/{STAGE_DIRS['graph']}"
MOTION_DIR = f"{STUDY}/{STAGE_DIRS['motion']}"
SEGMENTS_LOG = f"logs/studies/{{study}}/{STAGE_DIRS['segments']}"
GRAPH_LOG = f"logs/studies/{{study}}/{STAGE_DIRS['graph']}"
MOTION_LOG = f"logs/studies/{{study}}/{STAGE_DIRS['motion']}"


use rule segment as study_segment with:
    output:
        f"{SEGMENTS_DIR}/segments.h5",
    log:
        f"{SEGMENTS_LOG}/segment.log",
    benchmark:
        f"{SEGMENTS_LOG}/segment.benchmark.tsv"


use rule distances as study_distances with:
    input:
        f"{SEGMENTS_DIR}/segments.h5",
    output:
        f"{SEGMENTS_DIR}/distances.h5",
    log:
        f"{SEGMENTS_LOG}/distances.log",
    benchmark:
        f"{SEGMENTS_LOG}/distances.benchmark.tsv"


use rule graph as study_graph with:
    input:
        distances=f"{SEGMENTS_DIR}/distances.h5",
        segments=f"{SEGMENTS_DIR}/segments.h5",
    output:
        graph=f"{GRAPH_DIR}/graph.graphml",
        summary=f"{GRAPH_DIR}/graph.json",
    log:
        f"{GRAPH_LOG}/graph.log",
    benchmark:
        f"{GRAPH_LOG}/graph.benchmark.tsv"


use rule synthesize as study_synthesize with:
    input:
        graph=f"{GRAPH_DIR}/graph.graphml",
        segments=f"{SEGMENTS_DIR}/segments.h5",
    output:
        amc=f"{MOTION_DIR}/motion.amc",
        path=f"{MOTION_DIR}/path.tsv",
    log:
        f"{MOTION_LOG}/synthesize.log",
    benchmark:
        f"{MOTION_LOG}/synthesize.benchmark.tsv"


use rule metrics as study_metrics with:
    input:
        amc=f"{MOTION_DIR}/motion.amc",
        path=f"{MOTION_DIR}/path.tsv",
        asf=lambda w: dataset(job_dataset(w)).asf,
        sources=f"{SEGMENTS_DIR}/segments.h5",
    output:
        f"{MOTION_DIR}/metrics.json",
    log:
        f"{MOTION_LOG}/metrics.log",
    benchmark:
        f"{MOTION_LOG}/metrics.benchmark.tsv"


localrules:
    study_summary,


rule study_summary:
    """One row per grid point: graph size and connectivity, transition rate, smoothness, diversity."""
    input:
        metrics=lambda w: [
            f"{STUDY.format(study=w.study)}/{p}/metrics.json" for p in study_points(w)
        ],
        graphs=lambda w: [
            f"{STUDY.format(study=w.study)}/{graph_dir(p)}/graph.json" for p in study_points(w)
        ],
    output:
        table=report(
            f"{STUDY}/summary.tsv",
            caption="../report/study_table.rst",
            category="studies",
            subcategory="{study}",
        ),
        plot=report(
            f"{STUDY}/summary.png",
            caption="../report/study_plot.rst",
            category="studies",
            subcategory="{study}",
        ),
    log:
        f"logs/studies/{{study}}/summary.log",
    benchmark:
        f"logs/studies/{{study}}/summary.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        points=lambda w: STUDIES[w.study].points.dataframe.to_dict("records"),
        varied=lambda w: STUDIES[w.study].varied,
        dataset=lambda w: STUDIES[w.study].dataset,
    script:
        "../scripts/study_summary.py"
