"""Job bodies of the workflow on small hand-made inputs (the bad-input paths of the analysis)."""

import numpy as np
import pandas as pd
import pytest

from octotune import OCTOMAP_PARAMETERS, POINT_CLOUD_PARAMETERS
from octotune.dataset import ZED_HD720
from octotune.fileio import write_parquet
from octotune.workflow import nca_job, reduction_pair_spec, split_cloud_set_id, verification_settings

DATASET_YAML = f"""name: lab
environment: building
texture: voronoi
layout: T
camera: {dict(ZED_HD720)}
ground: {{normal: [0.0, -1.0, 0.0], offset: 1.0}}
boxes:
  - {{center: [0.0, 0.8, 3.0], size: [0.8, 0.4, 0.4]}}
"""


@pytest.fixture
def dataset(tmp_path):
    d = tmp_path / "lab"
    d.mkdir()
    (d / "dataset.yaml").write_text(DATASET_YAML)
    return d


def _reduction_table(n=300, seed=0):
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({p: 0 for p in POINT_CLOUD_PARAMETERS}, index=range(n))
    df["block_size"] = rng.choice([3, 7], n)
    df["uniqueness_ratio"] = rng.choice([5, 15], n)
    for p in OCTOMAP_PARAMETERS:
        df[p] = rng.choice([0.14, 0.26, 0.38], n)
    df["TPR"] = np.clip(df["p_t"] + 0.01 * rng.normal(size=n), 0, 1)
    df["FDR"] = np.clip(1 - df["p_miss"] + 0.01 * rng.normal(size=n), 0, 1)
    return df


def test_nca_job_skips_an_all_nan_metric_and_weighs_the_other(dataset, tmp_path, caplog):
    table = _reduction_table()
    table["TPR"] = np.nan
    table.loc[::7, "FDR"] = np.nan                     # NaN rows are left out of the fit
    write_parquet(table, tmp_path / "reduction.parquet")
    out = tmp_path / "nca.parquet"
    nca_job(dataset, tmp_path / "reduction.parquet", {"solver": "lbfgs", "random_state": 0}, out)
    weights = pd.read_parquet(out)
    assert set(weights["metric"]) == {"FDR"}
    assert "no NCA fit" in caplog.text
    # constant parameters are excluded; the one that drives FDR weighs most
    assert set(weights["parameter"]) == {"block_size", "uniqueness_ratio", *OCTOMAP_PARAMETERS}
    assert weights.set_index("parameter")["normalised_weight"].idxmax() == "p_miss"


def test_verification_settings_are_seeded_and_start_with_the_defaults():
    from octotune.config import load_config
    from conftest import ROOT

    config = load_config(ROOT / "config.yaml")
    a = verification_settings("d", "cs", config)
    assert a == verification_settings("d", "cs", config)
    assert a != verification_settings("d", "other", config)
    assert a[0] == {k: config["mapping"]["defaults"][k] for k in ("p_max", "p_hit", "p_miss", "p_min")}
    assert len(a) == 1 + config["verification"]["settings"]
    spec = reduction_pair_spec("b", ["c", "a", "b"], config)
    assert spec["dataset_index"] == 1 and spec["n_datasets"] == 3


def test_split_cloud_set_id():
    assert split_cloud_set_id("md0_nd80_bs7_dm1_c30_ru15_hh_dw200_dv2") == ("md0_nd80_bs7_dm1_c30_ru15_hh",
                                                                             "dw200_dv2")
