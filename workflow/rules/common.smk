# Glue between the config and the rules: the mgpipe.workflow package decides (config types,
# datasets, studies, each stage's options); here are the input functions and how jobs call mgpipe.

import shlex
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.settings.types import DeploymentMethod

from mgpipe.core.errors import InputError
from mgpipe.workflow.codehash import stage_hash
from mgpipe.workflow.config import (
    check_config,
    check_yaml_file,
    load_schema,
    name_pattern,
    name_wildcard,
)
from mgpipe.workflow.datasets import CMU_DIR, Datasets, rule_free_names
from mgpipe.workflow.interpreter import interpreter
from mgpipe.workflow.messages import RunMessages, clear_run_record, write_run_record
from mgpipe.workflow.options import follow_spec, opts, stage_options
from mgpipe.workflow.resources import job_mem_mb, job_runtime
from mgpipe.workflow.studies import STAGE_DIRS, check_segment_params, graph_dir, load_studies
from mgpipe.workflow.summary import graph_warnings
from mgpipe.workflow.targets import (
    CAPTIONS,
    PLOTS,
    batch_targets,
    dataset_targets,
    path_targets,
)

SCHEMA_PATH = Path(workflow.basedir) / "workflow/schemas/config.schema.yaml"
SCHEMA = load_schema(SCHEMA_PATH)
# The last lines of a run that stops are mgpipe's: the ERROR line and what to do next
# (mgpipe.workflow.messages; the handlers below and in the Snakefile).
MESSAGES = RunMessages.install()


def checked(fn, *args):
    """``fn(*args)`` with its InputError turned into Snakemake's WorkflowError, shown as the one
    line ``ERROR …`` (MESSAGES)."""
    try:
        return fn(*args)
    except InputError as err:
        MESSAGES.raised.append(str(err))
        raise WorkflowError(str(err)) from None


onstart:
    write_run_record()


onsuccess:
    clear_run_record()


onerror:
    clear_run_record()
    MESSAGES.end(log)


# Jobs run mgpipe with the Python that runs Snakemake (its environment holds mgpipe; cluster jobs
# re-run that Python), or with --use-conda the rule environment's Python on this checkout's src/.
if DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method:
    SRC = Path(workflow.basedir) / "src"
    MGPIPE = f"PYTHONPATH={shlex.quote(str(SRC))} python -m mgpipe"
else:
    MGPIPE = f"{shlex.quote(interpreter())} -m mgpipe"


def dataset(ds):
    """The resolved dataset (its files found and checked), or the one-line error."""
    return checked(DATASETS.__getitem__, ds)


def clip_files(ds):
    """The dataset's clip HDF5 files, in dataset order (the segment stage keeps this order)."""
    return [f"results/{ds}/clips/{clip}.h5" for clip in dataset(ds).clips]


def job_dataset(w):
    """The dataset a job works on: its {ds}, or its study's or path study's (so the study rules
    keep the dataset inputs and params of the pipeline rules they reuse)."""
    if "study" in w.keys():
        return STUDIES[w.study].dataset
    if "pstudy" in w.keys():
        return PATH_STUDIES[w.pstudy].dataset
    return w.ds


def study_points(w):
    return list(STUDIES[w.study].points.instance_patterns)
