# Glue between the config and the rules: the mgpipe.workflow package decides (config types,
# datasets, studies); here are the input functions and the helpers that write stage options.

import shlex
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.settings.types import DeploymentMethod

from mgpipe.core.errors import InputError
from mgpipe.workflow.codehash import stage_hash
from mgpipe.workflow.config import check_config, check_yaml_file, load_schema, name_pattern
from mgpipe.workflow.datasets import CMU_DIR, Datasets, rule_free_names
from mgpipe.workflow.interpreter import interpreter
from mgpipe.workflow.studies import (
    STAGE_DIRS,
    STUDY_PARAMS,
    check_segment_params,
    graph_dir,
    load_studies,
)
from mgpipe.workflow.targets import (
    PLOTS,
    batch_targets,
    dataset_targets,
    path_targets,
    render_targets,
)

SCHEMA_PATH = Path(workflow.basedir) / "workflow/schemas/config.schema.yaml"
SCHEMA = load_schema(SCHEMA_PATH)


def checked(fn, *args):
    """``fn(*args)`` with its InputError turned into Snakemake's one-line WorkflowError."""
    try:
        return fn(*args)
    except InputError as err:
        raise WorkflowError(str(err)) from None


# Jobs run mgpipe with the Python that runs Snakemake (its environment holds mgpipe; cluster jobs
# re-run that Python), or with --use-conda the rule environment's Python on this checkout's src/.
if DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method:
    SRC = Path(workflow.basedir) / "src"
    MGPIPE = f"PYTHONPATH={shlex.quote(str(SRC))} python -m mgpipe"
else:
    MGPIPE = f"{shlex.quote(interpreter())} -m mgpipe"


def opts(**kw):
    """``--name=value`` options (``_`` → ``-``); None and False leave one out, True is a flag.

    One string per rule: Snakemake's params trigger compares the set of values without their
    names, so the names must travel with the values (docs/workflow.md).
    """
    out = []
    for k, v in kw.items():
        flag = f"--{k.replace('_', '-')}"
        if v is None or v is False:
            continue
        if v is True:
            out.append(flag)
        else:
            out.append(shlex.quote(f"{flag}={v:g}" if isinstance(v, float) else f"{flag}={v}"))
    return " ".join(out)


def distance_args():
    d = config["distance"]
    return opts(
        metric=d["metric"],
        weights=weights_opt(d["weights"]),
        method=d["method"],
        keep_quantile=float(d["keep_quantile"]),
        keep_radius=None if d["keep_radius"] is None else float(d["keep_radius"]),
    )


def weights_opt(weights):
    return ",".join(f"{b}={w:g}" for b, w in sorted(weights.items())) or None


def dataset(ds):
    """The resolved dataset (its files found and checked), or the one-line error."""
    return checked(DATASETS.__getitem__, ds)


def clip_files(ds):
    """The dataset's clip HDF5 files, in dataset order (the segment stage keeps this order)."""
    return [f"results/{ds}/clips/{clip}.h5" for clip in dataset(ds).clips]


def path_study_dataset(w):
    return PATH_STUDIES[w.pstudy].dataset


def study_dataset(w):
    return STUDIES[w.study].dataset


def study_points(w):
    return list(STUDIES[w.study].points.instance_patterns)
