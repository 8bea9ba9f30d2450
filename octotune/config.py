"""Loading and validating the workflow config: the JSON schema first, then the rules the schema cannot say.

Every error names the config key and the rule it breaks, so a wrong value stops the run before any job.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from . import POINT_CLOUD_PARAMETERS
from .errors import InputError
from .params import MAPPING_GRID_KEYS, axis_values, dataset_names

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schemas" / "config.schema.yaml"


class ConfigError(InputError):
    """The config breaks the schema or one of the rules of the method."""


def merge(base, overlay):
    """Overlay ``overlay`` onto ``base`` as Snakemake's ``--configfile`` does (mappings merge, the rest replaces)."""
    out = copy.deepcopy(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_config(path, *overlays):
    """Read a config (and overlays, later ones winning) and validate it; returns the merged dict.

    A file that is itself an overlay (say ``configs/demo.yaml``) is laid over ``config.yaml`` of the project.
    """
    path = Path(path)
    docs = []
    for p in (path, *map(Path, overlays)):
        try:
            docs.append(yaml.safe_load(p.read_text()) or {})
        except FileNotFoundError:
            raise ConfigError(f"{p}: no such config file") from None
        except yaml.YAMLError as exc:
            raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    config = docs[0]
    if "results" not in config:  # an overlay given alone: lay it over the project's config.yaml
        base = SCHEMA_PATH.parents[1] / "config.yaml"
        config = merge(yaml.safe_load(base.read_text()), config)
    for doc in docs[1:]:
        config = merge(config, doc)
    validate_config(config)
    return config


def _schema_errors(config):
    import jsonschema

    schema = yaml.safe_load(SCHEMA_PATH.read_text())
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    out = []
    for e in errors:
        key = ".".join(str(p) for p in e.absolute_path) or "(top level)"
        if e.validator == "additionalProperties":
            extra = sorted(set(e.instance) - set(e.schema.get("properties", {})))
            out.append(f"config '{key}': unknown key(s) {', '.join(map(repr, extra))} (schema: additionalProperties)")
        else:
            out.append(f"config '{key}': {e.message} (schema: {e.validator})")
    return out


def validate_config(config):
    """Raise :class:`ConfigError` naming the key and the rule for the first problems found."""
    problems = _schema_errors(config)
    if problems:
        raise ConfigError("\n".join(problems))
    problems = []
    grid = config["point_cloud"]["grid"]
    values = {}
    for name in POINT_CLOUD_PARAMETERS:
        try:
            values[name] = axis_values(grid[name], f"point_cloud.grid.{name}")
        except InputError as exc:
            problems.append(str(exc))
    bs = values.get("block_size", [])
    if any(v % 2 == 0 or v < 1 for v in bs):
        problems.append(f"config 'point_cloud.grid.block_size': values {bs} include an even or non-positive "
                        "size; StereoSGBM's blockSize must be odd and >= 1")
    nd = values.get("num_disparities", [])
    if any(v <= 0 or v % 16 for v in nd):
        problems.append(f"config 'point_cloud.grid.num_disparities': values {nd} must be positive multiples of 16 "
                        "(StereoSGBM's numDisparities)")
    for name in ("pre_filter_cap",):
        if any(v < 1 or v > 63 for v in values.get(name, [])):
            problems.append(f"config 'point_cloud.grid.{name}': values must be in 1..63 (StereoSGBM's preFilterCap)")
    for name in ("uniqueness_ratio", "speckle_window_size", "speckle_range"):
        if any(v < 0 for v in values.get(name, [])):
            problems.append(f"config 'point_cloud.grid.{name}': values must be non-negative")
    mgrid = config["mapping"]["grid"]
    axes = {}
    for key in MAPPING_GRID_KEYS:
        try:
            axes[key] = axis_values(mgrid[key], f"mapping.grid.{key}")
        except InputError as exc:
            problems.append(str(exc))
    rule10 = "eq. (10): 1 > p_max >= p_hit >= 0.5 > p_miss >= p_min > 0"
    if axes.get("p_hit") and min(axes["p_hit"]) < 0.5:
        problems.append(f"config 'mapping.grid.p_hit': min {min(axes['p_hit'])} is below 0.5; {rule10}")
    if axes.get("p_max") and min(axes["p_max"]) < 0.5:
        problems.append(f"config 'mapping.grid.p_max': min {min(axes['p_max'])} is below 0.5; {rule10}")
    for key in ("p_miss", "p_min"):
        if axes.get(key) and max(axes[key]) >= 0.5:
            problems.append(f"config 'mapping.grid.{key}': max {max(axes[key])} is not below 0.5; {rule10}")
    if all(axes.get(k) for k in MAPPING_GRID_KEYS):
        from .params import octomap_settings

        if len(octomap_settings(mgrid)) == 0:
            problems.append(f"config 'mapping.grid': no setting satisfies {rule10}")
    d = config["mapping"]["defaults"]
    if not (d["p_max"] >= d["p_hit"] > 0.5 > d["p_miss"] >= d["p_min"]):
        problems.append(f"config 'mapping.defaults': {d} breaks p_max >= p_hit > 0.5 > p_miss >= p_min")
    synth = config["datasets"]["synthetic"]
    if synth["keyframes"] > synth["frames"]:
        problems.append(f"config 'datasets.synthetic.keyframes': {synth['keyframes']} keyframes exceed "
                        f"{synth['frames']} frames")
    names = dataset_names(config)
    if not names:
        problems.append("config 'datasets': no data set (synthetic disabled and none recorded)")
    elif len(names) < 2:
        problems.append(f"config 'datasets': {len(names)} data set; the train/test split needs at least 2")
    bad = [n for n in (config["datasets"].get("recorded") or {}) if not n.replace("-", "").replace("_", "").isalnum()]
    if bad:
        problems.append(f"config 'datasets.recorded': names {bad} must be letters, digits, '-' and '_'")
    if problems:
        raise ConfigError("\n".join(problems))
