# Run the workflow on a Slurm cluster, one Slurm job per Snakemake job (README "Scaling out"):
#   pip install -e '.[slurm]'          # snakemake-executor-plugin-slurm
#   snakemake --profile workflow/profiles/slurm all --default-resources slurm_account=ACCT slurm_partition=PART
# Memory and time come from each rule (mgpipe.workflow.resources: measured, scaled by the input's
# size, doubled on a retry) and CPUs from its threads, so --default-resources sets only what it
# names; without slurm_account the plugin guesses one. Jobs share files only (results/,
# resources/, logs/), so the working directory must be on a file system the nodes share, and the
# nodes must see this environment's Python at the same path. Fetch rules are local rules: they
# run on the submitting host, which usually has the network that compute nodes lack.
executor: slurm
jobs: 100                      # jobs in the queue at once
latency-wait: 60               # seconds to wait for outputs to appear on the shared file system
retries: 1                     # a job killed (scancel, time, memory) runs once more, with twice the resources
rerun-incomplete: true
keep-incomplete: true          # a failed or refused job leaves the previous output in place (every stage writes atomically: a file there is whole)
show-failed-logs: true         # a failing job prints its one-line ERROR from the log
printshellcmds: true
keep-going: true               # one dataset that fails does not stop the others in a batch
slurm-status-command: squeue   # sees a cancelled job at once (sacct: only with accounting storage)
slurm-keep-successful-logs: true   # Slurm's own job logs: .snakemake/slurm_logs/rule_{rule}/…/{jobid}.log
groups:
  convert: convert             # the clips' conversions go in one job …
group-components:
  convert: 16                  # … of up to 16 clips (each takes seconds; a Slurm job costs more)
default-resources:             # rules without their own figures (local rules, summaries)
  runtime: 30                  # minutes
  mem_mb: 2000
