"""Parameter spaces of the paper's eqs (6)-(13), built from integer step counts.

A grid axis is an explicit list of values or ``{"min": a, "max": b, "step": s}``; its values
are ``a + i*s`` for ``i = 0 .. round((b - a)/s)``, computed in decimal so that ``0.5 + 4*0.12`` is exactly
``0.98`` (no value lost or doubled by float steps).
"""

from __future__ import annotations

import itertools
from decimal import Decimal

import numpy as np

from . import MATCHER_PARAMETERS, OCTOMAP_DEFAULTS, POINT_CLOUD_PARAMETERS, SPECKLE_PARAMETERS
from .auc import optimisation_thresholds
from .errors import InputError

#: short tags used in file names, in POINT_CLOUD_PARAMETERS order (``mode`` is rendered as hh/sgbm)
FILE_TAGS = {"min_disparity": "md", "num_disparities": "nd", "block_size": "bs", "disp12_max_diff": "dm",
             "pre_filter_cap": "c", "uniqueness_ratio": "ru", "speckle_window_size": "dw",
             "speckle_range": "dv"}
MAPPING_GRID_KEYS = ("p_max", "p_hit", "p_miss", "p_min")


def axis_values(spec, key="grid"):
    """The values of one grid axis (list of int, float or bool), in ascending order."""
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise InputError(f"config '{key}': the list of values is empty")
        if len(set(spec)) != len(spec):
            raise InputError(f"config '{key}': values repeat in {list(spec)!r}")
        return list(spec)
    if not isinstance(spec, dict):
        raise InputError(f"config '{key}': expected {{min, max, step}} or a list of values, got {spec!r}")
    try:
        lo, hi = Decimal(str(spec["min"])), Decimal(str(spec["max"]))
    except KeyError as exc:
        raise InputError(f"config '{key}': missing '{exc.args[0]}'") from None
    step = Decimal(str(spec.get("step", 0))) if lo != hi else Decimal(1)
    if step <= 0:
        raise InputError(f"config '{key}.step': must be positive, got {spec.get('step')!r}")
    if hi < lo:
        raise InputError(f"config '{key}': max {spec['max']!r} is below min {spec['min']!r}")
    count = int((hi - lo) / step + Decimal("1e-9")) + 1
    is_int = all(isinstance(spec.get(k, 0), int) and not isinstance(spec.get(k, 0), bool)
                 for k in ("min", "max", "step"))
    values = [lo + i * step for i in range(count)]
    return [int(v) for v in values] if is_int else [float(v) for v in values]


def point_cloud_grid(grid_config):
    """dict name -> values for the nine StereoSGBM parameters (eq. 6)."""
    missing = [p for p in POINT_CLOUD_PARAMETERS if p not in grid_config]
    if missing:
        raise InputError(f"config 'point_cloud.grid': missing {', '.join(missing)}")
    return {p: axis_values(grid_config[p], f"point_cloud.grid.{p}") for p in POINT_CLOUD_PARAMETERS}


def _tag(name, value):
    if name == "mode":
        return "hh" if value else "sgbm"
    return f"{FILE_TAGS[name]}{value}"


def matcher_id(params):
    """File-name id of a matcher setting, e.g. ``md0_nd80_bs7_dm1_c30_ru15_hh``."""
    return "_".join(_tag(p, params[p]) for p in MATCHER_PARAMETERS)


def speckle_id(params):
    """File-name id of a speckle setting, e.g. ``dw200_dv2``."""
    return "_".join(_tag(p, params[p]) for p in SPECKLE_PARAMETERS)


def cloud_set_id(params):
    """File-name id of a cloud set: matcher id and speckle id."""
    return f"{matcher_id(params)}_{speckle_id(params)}"


def parse_matcher_id(text):
    """Inverse of :func:`matcher_id`: dict of the seven matcher parameters."""
    parts = text.split("_")
    if len(parts) != len(MATCHER_PARAMETERS):
        raise InputError(f"not a matcher id: {text!r}")
    out = {}
    for name, part in zip(MATCHER_PARAMETERS, parts):
        if name == "mode":
            if part not in ("hh", "sgbm"):
                raise InputError(f"not a matcher id: {text!r}")
            out[name] = part == "hh"
            continue
        tag = FILE_TAGS[name]
        if not part.startswith(tag) or not part[len(tag):].lstrip("-").isdigit():
            raise InputError(f"not a matcher id: {text!r}")
        out[name] = int(part[len(tag):])
    return out


def parse_cloud_set_id(text):
    """Inverse of :func:`cloud_set_id`: dict of the nine point cloud parameters."""
    parts = text.rsplit("_", 2)
    if len(parts) != 3 or not parts[1].startswith("dw") or not parts[2].startswith("dv"):
        raise InputError(f"not a cloud set id: {text!r}")
    out = parse_matcher_id(parts[0])
    out["speckle_window_size"] = int(parts[1][2:])
    out["speckle_range"] = int(parts[2][2:])
    return {p: out[p] for p in POINT_CLOUD_PARAMETERS}


def matcher_settings(grid):
    """Matcher settings (dicts of the seven matcher parameters), in grid order."""
    names = list(MATCHER_PARAMETERS)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def speckle_settings(grid):
    """Speckle settings (dicts of speckle_window_size, speckle_range), in grid order."""
    names = list(SPECKLE_PARAMETERS)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def cloud_sets(grid):
    """All point cloud parameter sets (eq. 9): matcher settings outer, speckle settings inner."""
    return [{**m, **s} for m in matcher_settings(grid) for s in speckle_settings(grid)]


def octomap_axes(grid_config):
    """dict of the four probability axes (p_max, p_hit, p_miss, p_min) of Table 2."""
    return {k: axis_values(grid_config[k], f"mapping.grid.{k}") for k in MAPPING_GRID_KEYS}


def _decimal_grid_index(value, lo, step):
    return int(round((Decimal(str(value)) - Decimal(str(lo))) / Decimal(str(step))))


def octomap_settings(grid_config):
    """(p_max, p_hit, p_miss, p_min) tuples satisfying eq. (10), in Table 2 order; float64 (M, 4)."""
    axes = octomap_axes(grid_config)
    rows = [(pmax, ph, pm, pmin)
            for pmax in axes["p_max"] for ph in axes["p_hit"] for pm in axes["p_miss"] for pmin in axes["p_min"]
            if 1 > pmax >= ph >= 0.5 > pm >= pmin > 0]
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def reduction_thresholds(p_min, p_max, step):
    """p_t from p_min to p_max in steps of ``step`` (decimal arithmetic, eq. 12's f(p_t))."""
    lo, hi, st = Decimal(str(p_min)), Decimal(str(p_max)), Decimal(str(step))
    count = int((hi - lo) / st + Decimal("1e-9")) + 1
    return [float(lo + i * st) for i in range(count)]


def reduction_settings(grid_config):
    """All OctoMap settings of the reduction analysis: float64 (N_o, 5) columns p_max, p_hit, p_miss, p_min, p_t."""
    step = grid_config["p_t_step"]
    rows = [(*s, pt) for s in octomap_settings(grid_config) for pt in reduction_thresholds(s[3], s[0], step)]
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def optimisation_settings(grid_config):
    """All OctoMap settings of the optimisation: float64 (M * points, 5), thresholds innermost."""
    points = grid_config["p_t_points"]
    rows = [(*s, pt) for s in octomap_settings(grid_config) for pt in optimisation_thresholds(s[3], s[0], points)]
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def reduction_pairs(n_cloud_sets, n_settings, n_datasets, dataset_index, seed):
    """The (cloud set, OctoMap setting) pairs of one data set (eq. 13).

    A seeded random permutation of all ``n_cloud_sets * n_settings`` pair indices is split into
    ``n_datasets`` groups of ``N_t = floor(N_p N_o / N_d)`` pairs; data set ``dataset_index`` (its index in the
    sorted list of data set names) takes group ``dataset_index``.  Returns int64 (N_t, 2): cloud set index,
    setting index, sorted by cloud set then setting.
    """
    if not 0 <= dataset_index < n_datasets:
        raise InputError(f"dataset index {dataset_index} outside 0..{n_datasets - 1}")
    total = n_cloud_sets * n_settings
    per = total // n_datasets
    perm = np.random.default_rng(seed).permutation(total)
    group = np.sort(perm[dataset_index * per:(dataset_index + 1) * per])
    return np.stack([group // n_settings, group % n_settings], axis=1).astype(np.int64)


def counts(config):
    """The four numbers of the config: N_p, N_o (reduction), optimisation maps, N_t per data set."""
    n_p = len(cloud_sets(point_cloud_grid(config["point_cloud"]["grid"])))
    n_o = len(reduction_settings(config["mapping"]["grid"]))
    n_opt = len(optimisation_settings(config["mapping"]["grid"]))
    n_d = len(dataset_names(config))
    return {"point_cloud_sets": n_p, "reduction_settings": n_o, "optimisation_settings": n_opt,
            "pairs_per_dataset": n_p * n_o // n_d if n_d else 0}


def dataset_names(config):
    """Sorted names of every data set of the config: synthetic ones and recorded ones."""
    names = []
    synth = config.get("datasets", {}).get("synthetic") or {}
    if synth.get("enabled", True):
        for env in synth.get("environments", []):
            for tex in synth.get("textures", []):
                for lay in synth.get("layouts", []):
                    names.append(f"{env}-{tex}-{lay}")
    names.extend((config.get("datasets", {}).get("recorded") or {}).keys())
    return sorted(names)


def default_setting():
    """OctoMap's defaults as a dict (p_max, p_hit, p_miss, p_min, p_t)."""
    return dict(OCTOMAP_DEFAULTS)


def add_arguments(parser):
    sub = parser.add_subparsers(dest="params_command", required=True, metavar="ACTION")
    p = sub.add_parser("count", help="print N_p, N_o (reduction), optimisation settings and N_t")
    p.add_argument("--configfile", default="config.yaml", help="config file (default: config.yaml)")
    p.add_argument("--json", action="store_true", help="print JSON")


def run(args):
    import json

    from .config import load_config

    config = load_config(args.configfile)
    c = counts(config)
    if args.json:
        print(json.dumps(c))
    else:
        print(f"point cloud sets (N_p):             {c['point_cloud_sets']}")
        print(f"OctoMap settings, reduction (N_o):  {c['reduction_settings']}")
        print(f"OctoMap settings, optimisation:     {c['optimisation_settings']}")
        print(f"pairs per data set (N_t):           {c['pairs_per_dataset']}")
    return 0
