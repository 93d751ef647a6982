"""mgpipe.workflow: what the workflow decides at parse time, tested without Snakemake."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest
from conftest import FIXTURES, REPO, WALK

from mgpipe.core.errors import InputError
from mgpipe.workflow.codehash import stage_hash
from mgpipe.workflow.config import check_config, check_yaml_file, coerce, load_schema, name_pattern
from mgpipe.workflow.datasets import Datasets
from mgpipe.workflow.options import STAGES, follow_spec, opts, point_value, stage_options
from mgpipe.workflow.paths import PATH_STUDY_PARAMS, load_path_studies
from mgpipe.workflow.studies import COLUMNS, STAGE_DIRS, STUDY_PARAMS, load_studies

SCHEMA = load_schema(REPO / "workflow/schemas/config.schema.yaml")
NAME = name_pattern(SCHEMA)


def base_config(**over) -> dict:
    cfg = {
        "datasets": {"walk": {"asf": str(WALK / "16.asf"), "amc": [str(WALK / "16_2*.amc")]}},
        "datasets_dir": None,
        "fps": 120,
        "segment": {"length": 30, "blend": 10},
        "graph": {"threshold": "auto", "prune": True, "contact_aware": False},
        "synthesis": {"frames": 2400, "seed": 0, "foot_cleanup": "all", "transition": "blend"},
        "studies": {},
    }
    cfg.update(over)
    return cfg


# --------------------------------------------------------------------------------------------
# config


def test_command_line_strings_get_the_schemas_types() -> None:
    # what Snakemake's YAML base loader makes of --config segment='{length: 60}' and friends
    cfg = base_config(
        segment={"length": "60", "blend": "10"},
        graph={"threshold": "1e-3", "prune": "false", "successor_factor": "7"},
        synthesis={"frames": "+700", "seed": "3"},
        datasets={"run16": {"cmu": {"subject": "16", "trials": ["35", "36"]}, "fps": "119.88"}},
        datasets_dir=2024,  # Snakemake's own top-level parser made this a number
        studies={"s": {"dataset": "run16", "grid": {"graph.threshold": ["auto", "4.5"]}}},
    )
    coerce(cfg, SCHEMA)
    assert cfg["segment"] == {"length": 60, "blend": 10}
    assert cfg["graph"] == {"threshold": 0.001, "prune": False, "successor_factor": 7}
    assert cfg["synthesis"] == {"frames": 700, "seed": 3}
    assert cfg["datasets"]["run16"] == {"cmu": {"subject": 16, "trials": [35, 36]}, "fps": 119.88}
    assert cfg["datasets_dir"] == "2024"
    assert cfg["studies"]["s"]["grid"]["graph.threshold"] == ["auto", 4.5]


def test_strings_the_schema_wants_stay_strings() -> None:
    cfg = base_config(datasets={"d": {"asf": "2024", "amc": ["true", "null"]}})
    before = copy.deepcopy(cfg)
    coerce(cfg, SCHEMA)
    assert cfg == before


@pytest.mark.parametrize(
    "over, message",
    [
        ({"segment": {"length": "abc"}}, "segment.length: 'abc' is not of type 'integer'"),
        (
            {"graph": {"threshold": "high"}},
            "graph.threshold: 'high' is none of: number > 0; 'auto'",
        ),
        (
            {"graph": {"threshold": "0"}},
            "graph.threshold: 0 is less than or equal to the minimum of 0",
        ),
        ({"synthesis": {"frames": "nan"}}, "synthesis.frames: 'nan' is not of type 'integer'"),
        ({"synthesis": {"frames": 10**10}}, "synthesis.frames: 10000000000 is greater than"),
        ({"synthesis": {"seed": -1}}, "synthesis.seed: -1 is less than the minimum of 0"),
        ({"segment": "{length: 60"}, "(a --config value must be YAML, quoted for the shell"),
        ({"bogus": 1}, "(top level): unknown key 'bogus' (known here: datasets, datasets_dir,"),
        # an unknown key suggests the nearest valid one (issue 22 #8)
        ({"segmnt": {"length": 3}}, "(top level): unknown key 'segmnt'; did you mean 'segment'?"),
        ({"segment": {"lenght": 3}}, "segment: unknown key 'lenght'; did you mean 'length'?"),
        (
            {"datasets": {"x": {"asf": "a.asf", "amcs": ["b.amc"]}}},
            "datasets.x: unknown key 'amcs'; did you mean 'amc'?",
        ),
        # `$` matches before a final newline: the name pattern ends at the end of the string
        ({"datasets": {"walk\n": {"asf": "a.asf", "amc": ["b.amc"]}}}, "'walk\\n' is not a usable"),
        ({"studies": {"s\n": {"dataset": "walk", "grid": {}}}}, "'s\\n' is not a usable name"),
    ],
)
def test_a_bad_value_is_named_in_one_line(over: dict, message: str) -> None:
    with pytest.raises(InputError) as err:
        check_config(base_config(**over), SCHEMA)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_foot_cleanup_is_one_word_and_an_unquoted_off_stays_off() -> None:
    """YAML 1.1 (Snakemake's config files) reads `foot_cleanup: off` and `[all, off]` as false;
    the enum takes it back as "off". True fits no word of the enum and is refused by name."""
    cfg = base_config(
        synthesis={"foot_cleanup": False},
        studies={"s": {"dataset": "walk", "grid": {"synthesis.foot_cleanup": ["all", False]}}},
    )
    check_config(cfg, SCHEMA)
    assert cfg["synthesis"]["foot_cleanup"] == "off"
    assert cfg["studies"]["s"]["grid"]["synthesis.foot_cleanup"] == ["all", "off"]
    for value in ("seams", "off", "all"):
        cfg = base_config(synthesis={"foot_cleanup": value})
        check_config(cfg, SCHEMA)
        assert cfg["synthesis"]["foot_cleanup"] == value
    for bad in (True, "yes", "none"):
        with pytest.raises(InputError, match="synthesis.foot_cleanup: .* is not one of"):
            check_config(base_config(synthesis={"foot_cleanup": bad}), SCHEMA)


def test_frames_maximum_is_the_packages() -> None:
    from mgpipe.synth import walk as synthesis

    frames = SCHEMA["properties"]["synthesis"]["properties"]["frames"]
    assert frames["maximum"] == getattr(synthesis, "MAX_FRAMES", frames["maximum"])


def test_yaml_errors_name_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "config.yaml"
    bad.write_text("datasets:\n  walk: {asf: a.asf\n  amc: [b]\n")
    with pytest.raises(InputError, match=r"config.yaml:3: expected valid YAML"):
        check_yaml_file(bad)
    check_yaml_file(tmp_path / "absent.yaml")  # Snakemake reports a missing file itself


# --------------------------------------------------------------------------------------------
# datasets


def test_a_broken_dataset_is_found_only_when_asked_for(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["datasets"]["broken"] = {"asf": str(tmp_path / "none.asf"), "amc": ["x/*.amc"]}
    ds = Datasets(cfg, NAME)  # nothing is read yet
    walk = ds["walk"]
    assert list(walk.clips) == ["16_20", "16_21", "16_22"] and walk.fps == 120.0
    with pytest.raises(InputError, match="dataset 'broken': missing .asf: .*none.asf matches"):
        ds["broken"]
    assert list(ds.broken(ds.names)) == ["broken"]
    with pytest.raises(InputError, match="dataset 'other': not defined"):
        ds["other"]


def test_local_dataset_checks(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(WALK / "16_21.amc", src / "a.AMC")
    cases = {
        "nofiles": ({"asf": str(WALK / "16.asf"), "amc": [str(tmp_path / "no/*.amc")]}, "no files"),
        "beside": (
            {"asf": str(FIXTURES / "tiny.asf"), "amc": [str(WALK / "16_21.amc")]},
            "mixed skeletons: " + str(WALK / "16_21.amc") + " sits beside",
        ),
        "bones": (
            {"asf": str(FIXTURES / "tiny.asf"), "amc": [str(src / "*.amc")]},
            "moves bones that",
        ),
        "twice": (
            {"asf": str(WALK / "16.asf"), "amc": [str(src / "*.amc"), str(tmp_path / "a.amc")]},
            "two clips named 'a'",
        ),
    }
    shutil.copy(WALK / "16_22.amc", tmp_path / "a.amc")
    cfg = base_config(datasets={name: spec for name, (spec, _) in cases.items()})
    ds = Datasets(cfg, NAME)
    for name, (_, message) in cases.items():
        with pytest.raises(InputError) as err:
            ds[name]
        assert f"dataset '{name}': " in str(err.value) and message in str(err.value), name


def test_clip_names_with_braces_are_refused(tmp_path: Path) -> None:
    shutil.copy(WALK / "16_21.amc", tmp_path / "br{ace}.amc")
    cfg = base_config(datasets={"d": {"asf": str(WALK / "16.asf"), "amc": [str(tmp_path / "*")]}})
    with pytest.raises(InputError, match=r"clip file .*br\{ace\}.amc: a clip name .* rename"):
        Datasets(cfg, NAME)["d"]


def test_cmu_dataset_points_at_the_fetched_files() -> None:
    cfg = base_config(datasets={"run16": {"cmu": {"subject": 16, "trials": [35, 36]}}})
    d = Datasets(cfg, NAME)["run16"]
    assert d.asf == "resources/cmu/16/16.asf"
    assert d.clips == {"16_35": "resources/cmu/16/16_35.amc", "16_36": "resources/cmu/16/16_36.amc"}


def test_datasets_dir_names_its_subfolders_and_is_the_batch(tmp_path: Path) -> None:
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "16.asf").symlink_to(WALK / "16.asf")
        (tmp_path / sub / "16_21.amc").symlink_to(WALK / "16_21.amc")
    (tmp_path / "empty").mkdir()
    ds = Datasets(base_config(datasets_dir=str(tmp_path)), NAME)
    assert ds.batch == ["a", "b"] and set(ds.names) == {"walk", "a", "b"}
    assert list(ds["a"].clips) == ["16_21"]
    with pytest.raises(InputError, match="subfolders \\['a'\\] have the names of datasets"):
        Datasets(
            base_config(datasets={"a": {"asf": "x", "amc": "y"}}, datasets_dir=str(tmp_path)), NAME
        )
    (tmp_path / "bad name").mkdir()
    (tmp_path / "bad name" / "x.asf").symlink_to(WALK / "16.asf")
    with pytest.raises(InputError, match="subfolder 'bad name' is not a usable dataset name"):
        Datasets(base_config(datasets_dir=str(tmp_path)), NAME)


# --------------------------------------------------------------------------------------------
# studies


def test_study_points_nest_parameters_in_pipeline_order() -> None:
    cfg = base_config(
        studies={"s": {"dataset": "walk", "grid": {"synthesis.seed": [0, 1], "segment.blend": [5]}}}
    )
    study = load_studies(cfg, {"walk"})["s"]
    assert study.dataset == "walk" and study.varied == ["synthesis_seed", "segment_blend"]
    assert list(study.points.instance_patterns) == [
        "segment_length~30/segment_blend~5/graph_threshold~auto/graph_contact_aware~False/"
        "synthesis_foot_cleanup~all/synthesis_transition~blend/synthesis_seed~0",
        "segment_length~30/segment_blend~5/graph_threshold~auto/graph_contact_aware~False/"
        "synthesis_foot_cleanup~all/synthesis_transition~blend/synthesis_seed~1",
    ]
    assert STAGE_DIRS["segments"] == "segment_length~{segment_length}/segment_blend~{segment_blend}"
    assert COLUMNS[-1] == "synthesis_seed"


def test_study_errors() -> None:
    bad = {"s": {"dataset": "walk", "grid": {"segment.blend": [40]}}}
    with pytest.raises(InputError, match="study 's': segment.blend \\(Nb=40\\) must not exceed"):
        load_studies(base_config(studies=bad), {"walk"})
    with pytest.raises(InputError, match="study 's': dataset 'walk' is not defined"):
        load_studies(base_config(studies=bad), set())


# --------------------------------------------------------------------------------------------
# stage options: one table, the same options from every kind of rule


def options_config(**over) -> dict:
    """A config as the Snakefile sees it (schema defaults filled), with studies over one point."""
    from snakemake.utils import validate

    cfg = base_config(
        paths={"f8": {"shape": "figure8", "size": 3, "length": 40, "frames": 720}},
        distance={"weights": {"lfemur": 2, "rfemur": 2.5}, "keep_radius": 4},
        **over,
    )
    check_config(cfg, SCHEMA)
    validate(cfg, str(REPO / "workflow/schemas/config.schema.yaml"))
    at = {k: [cfg[k.split(".")[0]][k.split(".")[1]]] for k in STUDY_PARAMS}
    cfg["studies"] = {"same": {"dataset": "walk", "grid": at}}
    path_at = {k: v for k, v in at.items() if k in PATH_STUDY_PARAMS}
    path_at.update({f"follow.{k}": [cfg["follow"][k]] for k in ("horizon", "commit")})
    path_at.update({"path": ["f8"], "follow.transition_cost": [cfg["follow"]["transition_cost"]]})
    cfg["path_studies"] = {"same": {"dataset": "walk", "grid": path_at}}
    check_config(cfg, SCHEMA)
    return cfg


def wildcards(pattern: str, **more: str) -> dict[str, str]:
    """A grid point's wildcards as Snakemake gives them: text, from its directory pattern."""
    return dict(part.split("~", 1) for part in pattern.split("/")) | more


def rule_kinds(cfg: dict) -> dict[str, dict[str, dict[str, str]]]:
    """Stage → rule kind → the wildcards a job of that kind gets (one grid point each)."""
    study = load_studies(cfg, {"walk"})["same"].points.instance_patterns
    path_study = load_path_studies(cfg, {"walk"})["same"].points.instance_patterns
    (point,), (path_point,) = list(study), list(path_study)
    kinds = {
        "dataset": {"ds": "walk"},
        "study": wildcards(point, study="same"),
        "path study": wildcards(path_point, pstudy="same"),
    }
    return {
        "segment": kinds,
        "distances": kinds,
        "graph": kinds,
        "synthesize": {k: v for k, v in kinds.items() if k != "path study"},
        "follow": {"path": {"ds": "walk", "path": "f8"}, "path study": kinds["path study"]},
    }


@pytest.mark.parametrize("over", [{}, {"graph": {"contact_aware": True, "threshold": 4.5}}])
def test_every_rule_kind_gives_a_stage_the_same_options(over: dict) -> None:
    """For the same values, a dataset's rule, a study point's, a path's and a path study
    point's get the same options: each stage's options are written once."""
    cfg = options_config(
        synthesis={"foot_cleanup": "seams", "seed": 3, "transition": "inertialize"}, **over
    )
    kinds = rule_kinds(cfg)
    assert set(kinds) == set(STAGES)
    for stage, rules in kinds.items():
        given = {kind: stage_options(stage, cfg, w) for kind, w in rules.items()}
        assert len(set(given.values())) == 1, (stage, given)
    assert "--contact-aware" in stage_options("graph", cfg, kinds["graph"]["path study"]) or not (
        over
    )
    assert stage_options("synthesize", cfg) == (
        "--frames=2400 --seed=3 --foot-cleanup=seams --transition=inertialize"
    )
    assert stage_options("distances", cfg) == (
        "--metric=joint_angle --weights=lfemur=2,rfemur=2.5 --method=auto --keep-radius=4"
        " --auto-degree=10 --auto-ceiling=0.9"
    )
    assert stage_options("follow", cfg, {"path": "f8"}) == (
        "--frames=720 --horizon=3 --commit=1 --transition-cost=0.01 --tolerance=0.5"
        " --foot-cleanup=seams --transition=inertialize"
    )


def test_a_grid_point_overrides_what_it_varies_and_nothing_else() -> None:
    cfg = options_config()
    point = wildcards(
        "segment_length~60/segment_blend~5/graph_threshold~8/graph_contact_aware~True/"
        "synthesis_foot_cleanup~off/synthesis_transition~blend/synthesis_seed~7",
        study="s",
        ds="ignored",
    )
    assert stage_options("segment", cfg, point) == "--length=60 --blend=5"
    assert stage_options("graph", cfg, point) == (
        "--threshold=8 --successor-factor=7 --auto-degree=10 --auto-ceiling=0.9 --contact-aware"
    )
    assert stage_options("synthesize", cfg, point) == (
        "--frames=2400 --seed=7 --foot-cleanup=off --transition=blend"
    )
    follow = {"path": "f8", "follow_horizon": "1.5", "follow_commit": "1", "path_size": "2"}
    assert stage_options("follow", cfg, follow).startswith("--frames=720 --horizon=1.5 --commit=1")
    assert json.loads(follow_spec(cfg, follow))["size"] == 2.0
    assert json.loads(follow_spec(cfg, {"path": "f8"}))["size"] == 3


def test_option_text_keeps_names_and_every_digit() -> None:
    """Names travel with values (Snakemake's params trigger compares values alone); a float is
    short where that loses nothing and whole where %g would cut it."""
    assert opts(length=30, blend=10) != opts(length=10, blend=30)
    assert opts(a=0.01, b=7.0, c=1e-05, d=True, e=False, f=None) == "--a=0.01 --b=7 --c=1e-05 --d"
    assert opts(threshold=4.1234567) == "--threshold=4.1234567"  # %g: 4.12346
    assert opts(title="a b") == "'--title=a b'"
    assert [point_value(t) for t in ("True", "False", "10", "0.5", "auto", "1e-3")] == [
        True,
        False,
        10,
        0.5,
        "auto",
        0.001,
    ]


def test_the_workflow_doc_names_every_workflow_file() -> None:
    """docs/workflow.md's file table names every file of the workflow and no file that is gone:
    Snakefile, config.yaml, everything under workflow/ and the mgpipe.workflow modules."""
    import re

    text = (REPO / "docs/workflow.md").read_text(encoding="utf-8")
    table = text[text.index("| file | holds |") :].split("\n\n", 1)[0]
    named = set()
    for row in table.splitlines()[2:]:
        tokens = re.findall(r"`([^`]+)`", row.split("|")[1])
        folder = str(Path(tokens[0]).parent)
        named |= {
            t if "/" in t or t in ("Snakefile", "config.yaml") else f"{folder}/{t}" for t in tokens
        }
    files = {"Snakefile", "config.yaml"}
    files |= {
        p.relative_to(REPO).as_posix()
        for root in ("workflow", "src/mgpipe/workflow")
        for p in (REPO / root).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }
    assert not files - named, f"docs/workflow.md does not name {sorted(files - named)}"
    assert not named - files, f"docs/workflow.md names files that are gone: {sorted(named - files)}"


# --------------------------------------------------------------------------------------------
# code hash: a new mgpipe reruns exactly the stages whose code changed


def _fake_package(root: Path) -> Path:
    pkg = root / "mgpipe"
    (pkg / "cli/commands").mkdir(parents=True)
    (pkg / "__init__.py").write_text("__version__ = '1'\n")
    (pkg / "cli/__init__.py").write_text("")
    (pkg / "cli/commands/__init__.py").write_text("")
    (pkg / "cli/commands/a.py").write_text(
        "def register(sub):\n    sub.add_parser('alpha')\n\n\n"
        "def run():\n    from ...core import f\n"
    )
    (pkg / "cli/commands/b.py").write_text(
        "from mgpipe import other\n\n\ndef register(sub):\n    sub.add_parser('beta')\n"
    )
    (pkg / "core.py").write_text("from .util import g\n\n\ndef f():\n    return g()\n")
    (pkg / "util.py").write_text("def g():\n    return 1\n")
    (pkg / "other.py").write_text("X = 1\n")
    return pkg


def test_stage_hash_follows_the_import_closure(tmp_path: Path) -> None:
    pkg = _fake_package(tmp_path)
    alpha, beta = stage_hash("alpha", pkg), stage_hash("beta", pkg)
    assert alpha != beta
    stage_hash.cache_clear()
    (pkg / "util.py").write_text("def g():\n    return 2\n")  # imported by core, imported by a
    assert stage_hash("alpha", pkg) != alpha and stage_hash("beta", pkg) == beta
    stage_hash.cache_clear()
    (pkg / "other.py").write_text("X = 2\n")  # only b's
    assert stage_hash("beta", pkg) != beta
    with pytest.raises(KeyError):
        stage_hash("gamma", pkg)


def test_stage_hash_reads_every_import_form(tmp_path: Path) -> None:
    pkg = _fake_package(tmp_path)
    (pkg / "cli/commands/c.py").write_text(
        "from ... import (  # two modules\n    util,  # the first\n    other,\n)\n"
        "import mgpipe.core as core\n\n\n"
        "def register(sub):\n    sub.add_parser(\n        'gamma')\n"
    )
    before = stage_hash("gamma", pkg)
    for module in ("util", "other", "core"):
        stage_hash.cache_clear()
        (pkg / f"{module}.py").write_text(f"# changed {module}\n")
        after = stage_hash("gamma", pkg)
        assert after != before, module
        before = after


def test_stage_hash_counts_data_files_and_modules_named_in_strings(tmp_path: Path) -> None:
    """A stage's code includes the files beside its modules (the viewer's page, style and
    script) and a module a string names as "mgpipe.<module>:<name>" (the figure registry)."""
    from mgpipe.workflow import codehash

    pkg = _fake_package(tmp_path)
    before = stage_hash("beta", pkg)
    (pkg / "page.js").write_text("let a = 1;\n")  # beside other.py, one of beta's modules
    stage_hash.cache_clear()
    assert stage_hash("beta", pkg) != before
    before = stage_hash("beta", pkg)
    (pkg / "named.py").write_text("X = 1\n")
    stage_hash.cache_clear()
    assert stage_hash("beta", pkg) == before  # not imported, not named: not beta's code
    (pkg / "other.py").write_text('FIGURES = ["mgpipe.named:X"]\n')
    stage_hash.cache_clear()
    codehash._scan.cache_clear()  # other.py's imports changed (a plan reads them once)
    before = stage_hash("beta", pkg)
    (pkg / "named.py").write_text("X = 2\n")
    stage_hash.cache_clear()
    assert stage_hash("beta", pkg) != before


def test_real_viewer_stage_counts_its_page_files() -> None:
    from mgpipe.workflow.codehash import PACKAGE_ROOT, stage_files

    files = {p.relative_to(PACKAGE_ROOT).as_posix() for p in stage_files("viewer")}
    for name in ("page.html", "viewer.css", "player.js"):
        assert f"viz/viewer/{name}" in files, name


def test_real_stages_have_distinct_code() -> None:
    stage_hash.cache_clear()
    hashes = {c: stage_hash(c) for c in ("convert", "segment", "distances", "synthesize", "render")}
    assert len(set(hashes.values())) == len(hashes)


# --------------------------------------------------------------------------------------------
# targets


def test_batch_targets_put_an_error_job_in_place_of_a_broken_dataset() -> None:
    from mgpipe.workflow.targets import batch_targets, dataset_targets

    out = batch_targets(["a", "b", "c"], ["b"])
    assert out == dataset_targets(["a", "c"]) + ["results/b/dataset-error"]
    assert "results/a.amc" in out and "results/a/viewer.html" in out
    assert not any(t.startswith("results/b/") and "dataset-error" not in t for t in out)


def test_rule_names_are_not_dataset_names() -> None:
    from mgpipe.workflow.datasets import rule_free_names

    assert rule_free_names(["walk", "run16"], {"all", "graph"}) == ["walk", "run16"]
    with pytest.raises(InputError, match="dataset 'graph': the name is a rule's name"):
        rule_free_names(["walk", "graph"], {"all", "graph"})
    with pytest.raises(InputError, match="path 'walk': the name is a rule's name"):
        rule_free_names(["figure8", "walk"], {"all", "walk"}, "path")  # walk: a dataset's rule


def test_jobs_name_one_interpreter_whichever_name_started_snakemake(tmp_path: Path) -> None:
    from mgpipe.workflow.interpreter import interpreter

    real = tmp_path / "python3.11"
    real.write_text("")
    for name in ("python", "python3"):
        (tmp_path / name).symlink_to(real.name)
    assert interpreter(str(tmp_path / "python3")) == str(tmp_path / "python")
    assert interpreter(str(tmp_path / "python")) == str(tmp_path / "python")
    assert interpreter(str(real)) == str(tmp_path / "python")
    other = tmp_path / "other"
    other.mkdir()
    (other / "python3").write_text("")  # a different interpreter: keeps its own name
    assert interpreter(str(other / "python3")) == str(other / "python3")


def test_graph_warnings_name_the_datasets(tmp_path):
    from mgpipe.workflow.summary import graph_warnings

    for ds, warns in (("ok", []), ("cmu09", ["the graph keeps 63 of 109 segments"])):
        (tmp_path / ds).mkdir()
        (tmp_path / ds / "graph.json").write_text(json.dumps({"warnings": warns}))
    got = graph_warnings(["ok", "cmu09", "unbuilt"], str(tmp_path))
    assert got == ["cmu09: the graph keeps 63 of 109 segments"]
