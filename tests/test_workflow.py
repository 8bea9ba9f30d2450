"""Real Snakemake on tiny real inputs: dry runs, an end-to-end run, reruns after a change."""

import hashlib
import re

import pandas as pd
import pytest
import yaml

from conftest import copy_workflow, snakemake

pytestmark = pytest.mark.workflow


def _jobs(dry_run_output):
    """rule -> count from the job stats table of a dry run."""
    stats = re.search(r"Job stats:\n(.*?)\n\n", dry_run_output, re.S)
    assert stats, dry_run_output[-2000:]
    out = {}
    for line in stats.group(1).splitlines()[2:]:
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] != "total":
            out[parts[0]] = int(parts[1])
    return out


@pytest.mark.parametrize("overlay", [None, "configs/demo.yaml", "configs/test.yaml"])
def test_dry_run_plans_every_stage(tmp_path, overlay):
    work = copy_workflow(tmp_path / "wf")
    args = ["-n"] + (["--configfile", overlay] if overlay else [])
    jobs = _jobs(snakemake(work, *args, timeout=300).stdout)
    for rule in ("datasets_synth", "datasets_join", "stereo_clouds", "evaluation_reduction", "mapping_verify",
                 "analysis_nca", "analysis_optimise", "analysis_validate", "analysis_summary", "report_pictures"):
        assert jobs.get(rule, 0) > 0, (rule, jobs)
    if overlay is None:  # the paper: 20 data sets x 160 matcher settings
        assert jobs["datasets_synth"] == 20
        assert jobs["stereo_clouds"] == 20 * 160
        assert jobs["analysis_optimise"] == 14 and jobs["analysis_validate"] == 6


def _digest(paths):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(paths)}


@pytest.fixture(scope="module")
def test_run(tmp_path_factory):
    work = copy_workflow(tmp_path_factory.mktemp("run") / "wf")
    snakemake(work, "-j2", "--configfile", "configs/test.yaml")
    return work


def test_end_to_end_outputs(test_run):
    r = test_run / "results"
    summary = (r / "summary.md").read_text()
    assert "paper" in summary.lower()
    for i in (5, 6, 7, 8):
        assert (r / "figures" / f"fig{i}.png").stat().st_size > 1000
    reduction = pd.read_parquet(r / "tables" / "reduction" / "building-voronoi-T.parquet")
    assert len(reduction) == 360                      # N_t = 4 cloud sets x 180 settings / 2 data sets
    assert reduction[["TP", "FP", "TN", "FN"]].to_numpy().min() >= 0
    assert (reduction["TP"] + reduction["FP"] + reduction["TN"] + reduction["FN"]).nunique() > 0
    verify = list((r / "verify").rglob("*.json"))
    assert len(verify) == 2
    assert all('"identical": true' in p.read_text() for p in verify)
    assert (r / "maps").exists() and list((r / "maps").rglob("*.default.bt"))
    for picture in ("stereo_pair", "disparity", "cloud", "maps"):
        assert (r / "pictures" / f"{picture}.png").stat().st_size > 1000


def test_widening_a_range_runs_only_the_new_settings(test_run, tmp_path):
    overlay = yaml.safe_load((test_run / "configs" / "test.yaml").read_text())
    overlay["point_cloud"]["grid"]["uniqueness_ratio"] = {"min": 5, "max": 25, "step": 10}
    wider = tmp_path / "wider.yaml"
    wider.write_text(yaml.safe_dump(overlay))
    out = snakemake(test_run, "-n", "--configfile", str(wider)).stdout
    jobs = _jobs(out)
    # one new matcher setting (r_u = 25) per data set; the old ones are kept
    assert jobs["stereo_clouds"] == 2, jobs
    blocks = [b for b in re.split(r"\n(?=(?:local)?rule )", out) if re.match(r"(local)?rule stereo_clouds:", b)]
    matchers = [re.search(r"matcher=(\S+)", b).group(1).rstrip(",") for b in blocks]
    assert len(matchers) == 2 and all("_ru25_" in m for m in matchers), matchers
    assert "datasets_synth" not in jobs and "datasets_join" not in jobs


def test_rerun_gives_byte_identical_tables(test_run):
    r = test_run / "results"
    tables = [*r.glob("tables/*.csv"), *r.glob("tables/*/*.parquet")]
    before = _digest(tables)
    snakemake(test_run, "-j2", "--configfile", "configs/test.yaml", "--forcerun", "evaluation_reduction",
              "analysis_optimise", "analysis_summary")
    assert _digest(tables) == before


def test_recorded_data_set_joins_the_run(test_run, tmp_path):
    """A recording in the data-set layout, listed under datasets.recorded, is planned like the others."""
    import shutil

    recording = tmp_path / "my-recording"
    shutil.copytree(test_run / "results" / "datasets" / "building-voronoi-T", recording)
    overlay = yaml.safe_load((test_run / "configs" / "test.yaml").read_text())
    overlay["datasets"]["recorded"] = {"lab-boxes": str(recording)}
    path = tmp_path / "recorded.yaml"
    path.write_text(yaml.safe_dump(overlay))
    out = snakemake(test_run, "-n", "--configfile", str(path)).stdout
    jobs = _jobs(out)
    assert jobs["datasets_join"] == 1 and "datasets_synth" not in jobs, jobs
    assert "keyframes/lab-boxes.parquet" in out
    assert jobs["stereo_clouds"] == 2                 # the recording's 2 matcher settings
