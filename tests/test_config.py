"""Config validation: the schema and the method's rules, with messages naming the key."""

import copy

import pytest
import yaml

from octotune.config import ConfigError, load_config, merge, validate_config
from octotune.params import counts

from conftest import ROOT, copy_workflow, snakemake


@pytest.fixture(scope="module")
def config():
    return load_config(ROOT / "config.yaml")


def test_paper_counts(config):
    assert counts(config) == {"point_cloud_sets": 1600, "reduction_settings": 1000,
                              "optimisation_settings": 1350, "pairs_per_dataset": 80000}


def test_overlays_are_valid():
    demo = load_config(ROOT / "config.yaml", ROOT / "configs" / "demo.yaml")
    test = load_config(ROOT / "configs" / "test.yaml")
    assert counts(demo)["point_cloud_sets"] < 100
    assert counts(test)["point_cloud_sets"] < counts(demo)["point_cloud_sets"]


def test_merge_overlays_mappings_and_replaces_lists():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    assert merge(base, {"a": {"c": [3]}}) == {"a": {"b": 1, "c": [3]}, "d": 1}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1}


@pytest.mark.parametrize("path, value, message", [
    (("point_cloud", "grid", "block_size"), {"min": 4, "max": 8, "step": 4}, "block_size"),
    (("mapping", "grid", "p_hit"), {"min": 0.38, "max": 0.98, "step": 0.12}, "p_hit"),
    (("point_cloud", "grid", "pre_filter_cap"), {"min": 10, "max": 50, "step": 0}, "pre_filter_cap.step"),
    (("point_cloud", "grid", "uniqueness_ratio"), {"min": 35, "max": 5, "step": 10}, "below min"),
    (("mapping", "grid", "p_miss"), {"min": 0.02, "max": 0.62, "step": 0.12}, "p_miss"),
    (("point_cloud", "grid", "num_disparities"), {"min": 40, "max": 40}, "num_disparities"),
])
def test_bad_values_name_the_key(config, path, value, message):
    bad = copy.deepcopy(config)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=message):
        validate_config(bad)


def test_unknown_key_is_named(config):
    bad = copy.deepcopy(config)
    bad["mapping"]["resolutoin"] = 0.1
    with pytest.raises(ConfigError, match="resolutoin"):
        validate_config(bad)


def test_snakemake_stops_before_any_job(tmp_path):
    work = copy_workflow(tmp_path / "wf")
    overlay = tmp_path / "bad.yaml"
    overlay.write_text(yaml.safe_dump({"point_cloud": {"grid": {"block_size": {"min": 4, "max": 4}}}}))
    proc = snakemake(work, "-n", "--configfile", str(overlay), check=False)
    assert proc.returncode != 0
    assert "point_cloud.grid.block_size" in proc.stderr + proc.stdout
    assert not (work / "results").exists()
