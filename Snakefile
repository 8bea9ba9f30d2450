# octotune: parameter reduction and optimisation for stereo point clouds and OctoMap maps
# (a reproduction of Sensors 2021, 21(21), 7004).  See README.md.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


include: "rules/common.smk"
include: "rules/datasets.smk"
include: "rules/stereo.smk"
include: "rules/mapping.smk"
include: "rules/evaluation.smk"
include: "rules/analysis.smk"
include: "rules/report.smk"


rule all:
    input:
        all_outputs(),
    default_target: True
