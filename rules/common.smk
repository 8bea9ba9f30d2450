# Config validation, the parameter spaces, wildcard constraints and input functions.

import re
import sys
from pathlib import Path

sys.path.insert(0, workflow.basedir)

from octotune.config import validate_config
from octotune import params as P
from octotune import workflow as W

# A wrong value stops here, before any job, with the key and the rule it breaks.
validate_config(config)

R = config["results"]
DATASETS = P.dataset_names(config)
PC_GRID = P.point_cloud_grid(config["point_cloud"]["grid"])
MATCHERS = [P.matcher_id(m) for m in P.matcher_settings(PC_GRID)]
SPECKLES = [P.speckle_id(s) for s in P.speckle_settings(PC_GRID)]
CLOUD_SETS = [P.cloud_set_id(c) for c in P.cloud_sets(PC_GRID)]
TRAIN, TEST = W.split(DATASETS, config["analysis"])
SAMPLES = W.sampled_cloud_sets(DATASETS, CLOUD_SETS, config)
REPORT_DATASET = (config.get("report") or {}).get("dataset") or TRAIN[0]
SUMMARY_TABLES = ["nca_weights", "nca_weights_summary", "optimisation_auc", "optimisation_best", "optimum_frequency",
                  "validation_auc", "validation_improvement", "naive_ranking", "verification"]
LOGS = f"{R}/logs"
BENCH = f"{R}/benchmarks"


wildcard_constraints:
    dataset="|".join(map(re.escape, DATASETS)) if DATASETS else "[^/]+",
    matcher=r"md-?\d+_nd\d+_bs\d+_dm-?\d+_c\d+_ru\d+_(hh|sgbm)",
    speckle=r"dw\d+_dv\d+",
    cloud_set=r"md-?\d+_nd\d+_bs\d+_dm-?\d+_c\d+_ru\d+_(hh|sgbm)_dw\d+_dv\d+",


def dataset_path(name):
    """A recorded data set's own directory, or the synthetic one this workflow renders."""
    recorded = config["datasets"].get("recorded") or {}
    return recorded.get(name, f"{R}/datasets/{name}")


def dataset_dir(wildcards):
    return dataset_path(wildcards.dataset)


def traces_of_matcher(dataset, matcher):
    return [f"{R}/traces/{dataset}/{matcher}/{s}.npz" for s in SPECKLES]


def traces_of(dataset):
    return [t for m in MATCHERS for t in traces_of_matcher(dataset, m)]


def trace_of_cloud_set(wildcards):
    matcher, speckle = W.split_cloud_set_id(wildcards.cloud_set)
    return f"{R}/traces/{wildcards.dataset}/{matcher}/{speckle}.npz"


def traces_of_dataset(wildcards):
    return traces_of(wildcards.dataset)


def naive_of_dataset(wildcards):
    return [f"{R}/naive/{wildcards.dataset}/{m}.parquet" for m in MATCHERS]


def reduction_of_dataset(wildcards):
    return [f"{R}/reduction/{wildcards.dataset}/{m}.parquet" for m in MATCHERS]


def all_outputs():
    out = [f"{R}/summary.md", f"{R}/tables/split.csv"]
    out += [f"{R}/figures/fig{i}.png" for i in (5, 6, 7, 8)]
    for d in DATASETS:
        out += [f"{R}/verify/{d}/{c}.json" for c in SAMPLES[d]["verify"]]
        out += [f"{R}/maps/{d}/{c}.default.bt" for c in SAMPLES[d]["maps"]]
    out += [f"{R}/pictures/{p}.png" for p in ("stereo_pair", "disparity", "cloud", "maps")]
    return out
