# graph → a seeded walk, blended at every transition → results/{ds}.amc; metrics; render.


rule synthesize:
    """Walk the graph (seeded: same inputs and seed, byte-identical output) and blend transitions."""
    input:
        graph="results/{ds}/graph.graphml",
        segments="results/{ds}/segments.h5",
    output:
        amc="results/{ds}.amc",
        path=report(
            "results/{ds}/path.tsv",
            caption="../report/path.rst",
            category="{ds}",
            subcategory="synthesis",
        ),
    log:
        "logs/{ds}/synthesize.log",
    benchmark:
        "logs/{ds}/synthesize.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("synthesize"),
        runtime=job_runtime("synthesize"),
    params:
        args=lambda w: stage_options("synthesize", config, w),
        code=stage_hash("synthesize"),
    shell:
        f"{MGPIPE} synthesize -o {{output.amc:q}} --path={{output.path:q}} {{params.args}}"
        " -- {input.graph:q} {input.segments:q} > {log:q} 2>&1"


rule export_motion:
    """The synthesized motion as BVH (a BVH dataset's: on its own hierarchy) or glTF (.glb)."""
    input:
        amc="results/{ds}.amc",
        skeleton=lambda w: clip_files(w.ds)[0],  # the rig, as the clips hold it
    output:
        "results/{ds}.{fmt}",
    log:
        "logs/{ds}/export_{fmt}.log",
    wildcard_constraints:
        fmt="bvh|glb",
    conda:
        "../envs/mgpipe.yaml"
    params:
        args=lambda w: opts(fps=dataset(w.ds).fps),
        code=stage_hash("export"),
    shell:
        f"{MGPIPE} export --skeleton={{input.skeleton:q}} -o {{output:q}} {{params.args}}"
        " -- {input.amc:q} > {log:q} 2>&1"


rule metrics:
    """Quality of the synthesized motion against its source clips (docs/design.md)."""
    input:
        amc="results/{ds}.amc",
        path="results/{ds}/path.tsv",
        asf=lambda w: dataset(job_dataset(w)).asf,
        sources="results/{ds}/segments.h5",  # every clip of the graph, on its skeleton
    output:
        report(
            "results/{ds}/metrics.json",
            caption="../report/metrics.rst",
            category="{ds}",
            subcategory="synthesis",
        ),
    log:
        "logs/{ds}/metrics.log",
    benchmark:
        "logs/{ds}/metrics.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("metrics"),
        runtime=job_runtime("metrics"),
    params:
        args=lambda w: opts(fps=dataset(job_dataset(w)).fps),
        code=stage_hash("metrics"),
    shell:
        f"{MGPIPE} metrics --asf={{input.asf:q}} --path={{input.path:q}} --json={{output:q}}"
        " {params.args} --sources {input.sources:q} -- {input.amc:q} > {log:q} 2>&1"


rule render:
    """Figures of the graph and the walk, and an animation of the synthesized motion."""
    input:
        segments="results/{ds}/segments.h5",
        distances="results/{ds}/distances.h5",
        graph="results/{ds}/graph.graphml",
        summary="results/{ds}/graph.json",
        amc="results/{ds}.amc",
        path="results/{ds}/path.tsv",
    output:
        plots=[
            report(
                f"results/{{ds}}/plots/{p}.png",
                caption=f"../report/{CAPTIONS[p]}",
                category="{ds}",
                subcategory="figures",
            )
            for p in PLOTS
        ],
        gif=report(
            "results/{ds}/{ds}.gif",
            caption="../report/animation.rst",
            category="{ds}",
            subcategory="figures",
        ),
    log:
        "logs/{ds}/render.log",
    benchmark:
        "logs/{ds}/render.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("render"),
        runtime=job_runtime("render"),
    params:
        plots_dir=lambda w, output: str(Path(output.plots[0]).parent),
        code=stage_hash("render"),
    shell:
        f"{MGPIPE} render --segments={{input.segments:q}} --distances={{input.distances:q}}"
        " --graph={input.graph:q} --amc={input.amc:q} --path={input.path:q}"
        " --dataset={wildcards.ds:q} --plots-dir={params.plots_dir:q} --gif={output.gif:q}"
        " --no-mp4 > {log:q} 2>&1"
