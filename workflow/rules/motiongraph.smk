# clips → segments → distances → graph, for dataset {ds}. Each stage's options come from
# stage_options (mgpipe.workflow.options); study rules reuse these rules with `use rule`, and the
# same call gives them their grid point's values (from the wildcards).


rule convert:
    """One ASF/AMC or BVH clip → HDF5 (FK computed once; the motion file's sha256 recorded)."""
    input:
        unpack(lambda w: dataset(w.ds).convert_inputs(w.clip)),
    output:
        "results/{ds}/clips/{clip}.h5",
    log:
        "logs/{ds}/convert/{clip}.log",
    benchmark:
        "logs/{ds}/convert/{clip}.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("convert"),
        runtime=job_runtime("convert"),
    params:
        args=lambda w: opts(**dataset(w.ds).convert_options(w.clip)),
        code=stage_hash("convert"),
    shell:
        f"{MGPIPE} convert -o {{output:q}} {{params.args}} -- {{input.files:q}} > {{log:q}} 2>&1"


rule segment:
    """Cut the dataset's clips into segments of L frames: the graph's nodes."""
    input:
        lambda w: clip_files(job_dataset(w)),
    output:
        "results/{ds}/segments.h5",
    log:
        "logs/{ds}/segment.log",
    benchmark:
        "logs/{ds}/segment.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("segment"),
        runtime=job_runtime("segment"),
    params:
        args=lambda w: stage_options("segment", config, w),
        code=stage_hash("segment"),
        note=lambda w: dataset(job_dataset(w)).pool_note,
    shell:
        "echo {params.note:q} > {log:q}; "
        f"{MGPIPE} segment -o {{output:q}} {{params.args}} -- {{input:q}} >> {{log:q}} 2>&1"


SHARDS = int(config["distance"]["shards"])


rule distances:
    """Distance of every transition i→j over the Nb frames it would blend (one job)."""
    input:
        "results/{ds}/segments.h5",
    output:
        "results/{ds}/distances.h5",
    log:
        "logs/{ds}/distances.log",
    benchmark:
        "logs/{ds}/distances.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    threads: 4  # rows split over up to 4 threads; Snakemake caps this at --cores
    resources:
        mem_mb=job_mem_mb("distances"),
        runtime=job_runtime("distances"),
    params:
        args=lambda w: stage_options("distances", config, w),
        code=stage_hash("distances"),
    shell:
        f"{MGPIPE} distances -o {{output:q}} --threads={{threads}} {{params.args}}"
        " -- {input:q} > {log:q} 2>&1"


if SHARDS > 1:  # the dataset's distances as S jobs plus a merge (studies keep one job)

    rule distances_shard:
        """Shard k of S of the distance stage (one cluster job each; merged below)."""
        input:
            "results/{ds}/segments.h5",
        output:
            temp(f"results/{{ds}}/distances/shard{{k}}of{SHARDS}.h5"),
        log:
            "logs/{ds}/distances/shard{k}.log",
        benchmark:
            "logs/{ds}/distances/shard{k}.benchmark.tsv"
        wildcard_constraints:
            k=r"\d+",
        conda:
            "../envs/mgpipe.yaml"
        threads: 4
        resources:
            mem_mb=job_mem_mb("distances"),
            runtime=job_runtime("distances"),
        params:
            args=lambda w: stage_options("distances", config, w),
            shard=lambda w: f"--shard={w.k}/{SHARDS}",
            code=stage_hash("distances"),
        shell:
            f"{MGPIPE} distances -o {{output:q}} --threads={{threads}} {{params.shard}}"
            " {params.args} -- {input:q} > {log:q} 2>&1"

    rule merge_distances:
        """The S shards joined: the same file as one job writes."""
        input:
            expand("results/{{ds}}/distances/shard{k}of{s}.h5", k=range(1, SHARDS + 1), s=SHARDS),
        output:
            "results/{ds}/distances.h5",
        log:
            "logs/{ds}/distances.log",
        benchmark:
            "logs/{ds}/distances.benchmark.tsv"
        conda:
            "../envs/mgpipe.yaml"
        resources:
            mem_mb=job_mem_mb("merge-distances"),
            runtime=job_runtime("merge-distances"),
        params:
            code=stage_hash("merge-distances"),
        shell:
            f"{MGPIPE} merge-distances -o {{output:q}} -- {{input:q}} > {{log:q}} 2>&1"

    ruleorder: merge_distances > distances


rule graph:
    """Edges under the threshold, natural successors, probabilities; pruned to the largest SCC."""
    input:
        distances="results/{ds}/distances.h5",
        segments="results/{ds}/segments.h5",
    output:
        graph="results/{ds}/graph.graphml",
        summary=report(
            "results/{ds}/graph.json",
            caption="../report/graph.rst",
            category="{ds}",
            subcategory="motion graph",
        ),
    log:
        "logs/{ds}/graph.log",
    benchmark:
        "logs/{ds}/graph.benchmark.tsv"
    conda:
        "../envs/mgpipe.yaml"
    resources:
        mem_mb=job_mem_mb("graph"),
        runtime=job_runtime("graph"),
    params:
        args=lambda w: stage_options("graph", config, w),
        code=stage_hash("graph"),
    shell:
        f"{MGPIPE} graph -o {{output.graph:q}} {{params.args}}"
        " -- {input.distances:q} {input.segments:q} > {log:q} 2>&1"
