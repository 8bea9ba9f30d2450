import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
OCTOMAP_DATA = SHARED / "data" / "octomap"
WORKFLOW_FILES = ("Snakefile", "config.yaml", "rules", "scripts", "schemas", "configs", "envs", "report")


def copy_workflow(dest):
    """A copy of the workflow (not the package: that is imported from the installed project)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for name in WORKFLOW_FILES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name)
        else:
            shutil.copy2(src, dest / name)
    return dest


def snakemake(workdir, *args, check=True, timeout=900):
    """Run real Snakemake in ``workdir``; returns the CompletedProcess (stdout and stderr as text)."""
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=workdir, capture_output=True,
                          text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n"
                             f"{proc.stderr[-6000:]}")
    return proc


@pytest.fixture(scope="session")
def octomap_data():
    if not OCTOMAP_DATA.is_dir():
        pytest.fail(f"missing the shared OctoMap test data at {OCTOMAP_DATA}")
    return OCTOMAP_DATA
