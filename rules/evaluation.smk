# Node classification against the ground truth: the reduction table of each data set (its N_t pairs of
# cloud set and OctoMap setting, eq. 13) and the naive-map table that ranks the cloud sets.


rule evaluation_reduction:
    input:
        dataset=dataset_dir,
        traces=lambda wc: traces_of_matcher(wc.dataset, wc.matcher),
    output:
        f"{R}/reduction/{{dataset}}/{{matcher}}.parquet",
    params:
        pairs=lambda wc: W.reduction_pair_spec(wc.dataset, DATASETS, config),
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/evaluation_reduction/{{dataset}}/{{matcher}}.log",
    benchmark:
        f"{BENCH}/evaluation_reduction/{{dataset}}/{{matcher}}.tsv"
    script:
        "../scripts/evaluation_reduction.py"


rule evaluation_tables:
    input:
        reduction=reduction_of_dataset,
        naive=naive_of_dataset,
    output:
        reduction=f"{R}/tables/reduction/{{dataset}}.parquet",
        naive=f"{R}/tables/naive/{{dataset}}.parquet",
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/evaluation_tables/{{dataset}}.log",
    script:
        "../scripts/evaluation_tables.py"
