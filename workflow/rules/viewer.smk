# A motion and its path.tsv → a self-contained HTML viewer (plotly.js inlined, no network).
# Any motion with a path.tsv gets one with `use rule viewer as …`, e.g. path-following outputs:
#   use rule viewer as path_viewer with:
#       input: segments=..., amc="results/{ds}/paths/{name}.amc", path=".../{name}.tsv"
#       output: report("results/{ds}/paths/{name}.html", ...)
#       params: args=lambda w: opts(title=w.name), code=stage_hash("viewer")


rule viewer:
    """The synthesized motion in 3D in any browser: orbit, play at real speed, scrub, transitions."""
    input:
        segments="results/{ds}/segments.h5",
        amc="results/{ds}.amc",
        path="results/{ds}/path.tsv",
    output:
        report(
            "results/{ds}/viewer.html",
            caption="../report/viewer.rst",
            category="{ds}",
            subcategory="figures",
        ),
    log:
        "logs/{ds}/viewer.log",
    benchmark:
        "logs/{ds}/viewer.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("viewer"),
        runtime=job_runtime("viewer"),
    params:
        args=lambda w: opts(title=w.ds),
        code=stage_hash("viewer"),
    shell:
        f"{MGPIPE} viewer --segments={{input.segments:q}} --amc={{input.amc:q}}"
        " --path={input.path:q} -o {output:q} {params.args} > {log:q} 2>&1"


rule overview:
    """A small page that plays the motion inside the single-file report (which drops the
    viewer and the GIF: over the 2 MB a data URL may have), with the metrics and graph tables."""
    input:
        segments="results/{ds}/segments.h5",
        amc="results/{ds}.amc",
        path="results/{ds}/path.tsv",
        metrics="results/{ds}/metrics.json",
        summary="results/{ds}/graph.json",
    output:
        report(
            "results/{ds}/overview.html",
            caption="../report/overview.rst",
            category="{ds}",
            subcategory="motion",
        ),
    log:
        "logs/{ds}/overview.log",
    benchmark:
        "logs/{ds}/overview.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    params:
        args=lambda w: opts(title=w.ds),
        code=stage_hash("overview"),
    shell:
        f"{MGPIPE} overview --segments={{input.segments:q}} --amc={{input.amc:q}}"
        " --path={input.path:q} --metrics={input.metrics:q}"
        " --graph-summary={input.summary:q} -o {output:q} {params.args} > {log:q} 2>&1"
