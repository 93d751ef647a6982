# Path following (docs/follow.md): motion that walks each configured path (config `paths:`),
# its metrics against the path and the sources; path studies over the graph, search and path.

from mgpipe.workflow.paths import (
    PATH_STAGE_DIRS,
    check_paths,
    load_path_studies,
    write_follow_file,
)

checked(check_paths, config)
PATH_STUDIES = checked(load_path_studies, config, DATASETS)
PATH_STUDY = "results/path_studies/{pstudy}"
PATH_SEGMENTS_DIR = f"{PATH_STUDY}/{PATH_STAGE_DIRS['segments']}"
PATH_GRAPH_DIR = f"{PATH_STUDY}/{PATH_STAGE_DIRS['graph']}"
PATH_MOTION_DIR = f"{PATH_STUDY}/{PATH_STAGE_DIRS['motion']}"
PATH_LOG = "logs/path_studies/{pstudy}"


wildcard_constraints:
    path=r"[^/]+",
    path_size=r"[^/]+",
    pstudy=r"[^/]+",
    follow_horizon=r"[^/]+",
    follow_commit=r"[^/]+",
    follow_transition_cost=r"[^/]+",


localrules:
    paths,
    path_studies,
    path_study_summary,
    follow_file,
    path_study_follow_file,


rule paths:
    """Every configured path followed on every configured dataset: motion, walk, metrics,
    figures (the path under the trajectory) and the animation (the path on the ground)."""
    input:
        [f for ds in DATASETS.names for name in config["paths"] for f in path_targets(ds, name)],


rule follow_file:
    """The path to follow as the JSON file --follow reads: a polyline of any size, no
    command-line limit."""
    output:
        "results/{ds}/paths/{path}/follow.json",
    log:
        "logs/{ds}/paths/{path}/follow_file.log",
    params:
        spec=lambda w: follow_spec(config, w),
    run:
        write_follow_file(output[0], params.spec, log[0])


rule path_studies:
    """Every path study's summary table and plot."""
    input:
        expand(
            "results/path_studies/{pstudy}/summary.{ext}", pstudy=PATH_STUDIES, ext=["tsv", "png"]
        ),


rule follow:
    """Walk the graph along the path: incremental branch and bound over graph walks."""
    input:
        graph="results/{ds}/graph.graphml",
        segments="results/{ds}/segments.h5",
        follow="results/{ds}/paths/{path}/follow.json",
    output:
        amc="results/{ds}/paths/{path}.amc",
        path=report(
            "results/{ds}/paths/{path}/path.tsv",
            caption="../report/follow_path.rst",
            category="{ds}",
            subcategory="paths",
        ),
    log:
        "logs/{ds}/paths/{path}/follow.log",
    benchmark:
        "logs/{ds}/paths/{path}/follow.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        args=lambda w: stage_options("follow", config, w),
        code=stage_hash("synthesize"),
    shell:
        f"{MGPIPE} synthesize -o {{output.amc:q}} --path={{output.path:q}}"
        " --follow={input.follow:q} {params.args} -- {input.graph:q} {input.segments:q}"
        " > {log:q} 2>&1"


rule follow_metrics:
    """How the motion follows its path (deviation, progress) and its seams against the sources."""
    input:
        amc="results/{ds}/paths/{path}.amc",
        path="results/{ds}/paths/{path}/path.tsv",
        asf=lambda w: dataset(job_dataset(w)).asf,
        sources="results/{ds}/segments.h5",  # every clip of the graph, on its skeleton
        follow="results/{ds}/paths/{path}/follow.json",
    output:
        report(
            "results/{ds}/paths/{path}/metrics.json",
            caption="../report/follow_metrics.rst",
            category="{ds}",
            subcategory="paths",
        ),
    log:
        "logs/{ds}/paths/{path}/metrics.log",
    benchmark:
        "logs/{ds}/paths/{path}/metrics.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        args=lambda w: opts(fps=dataset(job_dataset(w)).fps),
        code=stage_hash("metrics"),
    shell:
        f"{MGPIPE} metrics --asf={{input.asf:q}} --path={{input.path:q}} --json={{output:q}}"
        " --follow={input.follow:q} {params.args} --sources {input.sources:q} -- {input.amc:q}"
        " > {log:q} 2>&1"


rule follow_render:
    """Figures and animation of a followed path: the path under the trajectory, on the ground."""
    input:
        segments="results/{ds}/segments.h5",
        distances="results/{ds}/distances.h5",
        graph="results/{ds}/graph.graphml",
        summary="results/{ds}/graph.json",
        amc="results/{ds}/paths/{path}.amc",
        path="results/{ds}/paths/{path}/path.tsv",
        follow="results/{ds}/paths/{path}/follow.json",
    output:
        plots=[
            report(
                f"results/{{ds}}/paths/{{path}}/plots/{p}.png",
                caption=f"../report/{CAPTIONS[p]}",
                category="{ds}",
                subcategory="paths",
            )
            for p in PLOTS
        ],
        gif=report(
            "results/{ds}/paths/{path}/{path}.gif",
            caption="../report/follow_animation.rst",
            category="{ds}",
            subcategory="paths",
        ),
    log:
        "logs/{ds}/paths/{path}/render.log",
    benchmark:
        "logs/{ds}/paths/{path}/render.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        plots_dir=lambda w, output: str(Path(output.plots[0]).parent),
        code=stage_hash("render"),
    shell:
        f"{MGPIPE} render --segments={{input.segments:q}} --distances={{input.distances:q}}"
        " --graph={input.graph:q} --amc={input.amc:q} --path={input.path:q}"
        " --dataset={wildcards.ds:q} --plots-dir={params.plots_dir:q} --gif={output.gif:q}"
        " --follow={input.follow:q} --no-mp4 > {log:q} 2>&1"


use rule viewer as follow_viewer with:
    input:
        segments="results/{ds}/segments.h5",
        amc="results/{ds}/paths/{path}.amc",
        path="results/{ds}/paths/{path}/path.tsv",
    output:
        report(
            "results/{ds}/paths/{path}/viewer.html",
            caption="../report/follow_viewer.rst",
            category="{ds}",
            subcategory="paths",
        ),
    log:
        "logs/{ds}/paths/{path}/viewer.log",
    benchmark:
        "logs/{ds}/paths/{path}/viewer.benchmark.tsv"
    params:
        args=lambda w: opts(title=f"{w.ds}: path {w.path}"),
        code=stage_hash("viewer"),


# ---- path studies: the pipeline's rules per grid point --------------------------------------
# Each keeps the params of the rule it uses: stage_options reads the point from the wildcards.


use rule segment as path_study_segment with:
    output:
        f"{PATH_SEGMENTS_DIR}/segments.h5",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['segments']}/segment.log",
    benchmark:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['segments']}/segment.benchmark.tsv"


use rule distances as path_study_distances with:
    input:
        f"{PATH_SEGMENTS_DIR}/segments.h5",
    output:
        f"{PATH_SEGMENTS_DIR}/distances.h5",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['segments']}/distances.log",
    benchmark:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['segments']}/distances.benchmark.tsv"


use rule graph as path_study_graph with:
    input:
        distances=f"{PATH_SEGMENTS_DIR}/distances.h5",
        segments=f"{PATH_SEGMENTS_DIR}/segments.h5",
    output:
        graph=f"{PATH_GRAPH_DIR}/graph.graphml",
        summary=f"{PATH_GRAPH_DIR}/graph.json",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['graph']}/graph.log",
    benchmark:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['graph']}/graph.benchmark.tsv"


use rule follow_file as path_study_follow_file with:
    output:
        f"{PATH_MOTION_DIR}/follow.json",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['motion']}/follow_file.log",


use rule follow as path_study_follow with:
    input:
        graph=f"{PATH_GRAPH_DIR}/graph.graphml",
        segments=f"{PATH_SEGMENTS_DIR}/segments.h5",
        follow=f"{PATH_MOTION_DIR}/follow.json",
    output:
        amc=f"{PATH_MOTION_DIR}/motion.amc",
        path=f"{PATH_MOTION_DIR}/path.tsv",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['motion']}/follow.log",
    benchmark:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['motion']}/follow.benchmark.tsv"


use rule follow_metrics as path_study_metrics with:
    input:
        amc=f"{PATH_MOTION_DIR}/motion.amc",
        path=f"{PATH_MOTION_DIR}/path.tsv",
        asf=lambda w: dataset(job_dataset(w)).asf,
        sources=f"{PATH_SEGMENTS_DIR}/segments.h5",
        follow=f"{PATH_MOTION_DIR}/follow.json",
    output:
        f"{PATH_MOTION_DIR}/metrics.json",
    log:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['motion']}/metrics.log",
    benchmark:
        f"{PATH_LOG}/{PATH_STAGE_DIRS['motion']}/metrics.benchmark.tsv"


rule path_study_summary:
    """One row per grid point: deviation, progress, seams and compute time of the followed path."""
    input:
        metrics=lambda w: [
            f"{PATH_STUDY.format(pstudy=w.pstudy)}/{p}/metrics.json"
            for p in PATH_STUDIES[w.pstudy].points.instance_patterns
        ],
    output:
        table=report(
            f"{PATH_STUDY}/summary.tsv",
            caption="../report/path_study_table.rst",
            category="path studies",
            subcategory="{pstudy}",
        ),
        plot=report(
            f"{PATH_STUDY}/summary.png",
            caption="../report/path_study_plot.rst",
            category="path studies",
            subcategory="{pstudy}",
        ),
    log:
        f"{PATH_LOG}/summary.log",
    benchmark:
        f"{PATH_LOG}/summary.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        points=lambda w: PATH_STUDIES[w.pstudy].points.dataframe.to_dict("records"),
        varied=lambda w: PATH_STUDIES[w.pstudy].varied,
        dataset=lambda w: PATH_STUDIES[w.pstudy].dataset,
        # written by each point's follow job (its benchmark), which its metrics.json waits for
        benchmarks=lambda w: [
            f"{PATH_LOG.format(pstudy=w.pstudy)}/{p}/follow.benchmark.tsv"
            for p in PATH_STUDIES[w.pstudy].points.instance_patterns
        ],
    script:
        "../scripts/path_study_summary.py"
