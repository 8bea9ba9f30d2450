# The paper's sections 3.2, 3.3 and 4.6: NCA weights, train/test split, grid-search optimisation against
# OctoMap's defaults, frequency of the optima, validation, figures 5-8 and the summary.


rule analysis_split:
    output:
        report(f"{R}/tables/split.csv", caption="../report/split.rst", category="Tables"),
    params:
        train=TRAIN,
        test=TEST,
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/analysis_split.log",
    script:
        "../scripts/analysis_split.py"


rule analysis_nca:
    input:
        dataset=dataset_dir,
        reduction=f"{R}/tables/reduction/{{dataset}}.parquet",
    output:
        f"{R}/nca/{{dataset}}.parquet",
    params:
        nca=config["analysis"]["nca"],
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/analysis_nca/{{dataset}}.log",
    benchmark:
        f"{BENCH}/analysis_nca/{{dataset}}.tsv"
    script:
        "../scripts/analysis_nca.py"


rule analysis_optimise:
    input:
        dataset=dataset_dir,
        naive=f"{R}/tables/naive/{{dataset}}.parquet",
        traces=traces_of_dataset,
    output:
        f"{R}/optimisation/{{dataset}}.parquet",
    params:
        ranks=W.selected_ranks(len(CLOUD_SETS), config["analysis"]),
        grid=config["mapping"]["grid"],
        defaults=config["mapping"]["defaults"],
        resolution=config["mapping"]["resolution"],
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/analysis_optimise/{{dataset}}.log",
    benchmark:
        f"{BENCH}/analysis_optimise/{{dataset}}.tsv"
    script:
        "../scripts/analysis_optimise.py"


rule analysis_validate:
    input:
        dataset=dataset_dir,
        naive=f"{R}/tables/naive/{{dataset}}.parquet",
        traces=traces_of_dataset,
        training=expand(f"{R}/optimisation/{{train}}.parquet", train=TRAIN),
    output:
        f"{R}/validation/{{dataset}}.parquet",
    params:
        ranks=W.selected_ranks(len(CLOUD_SETS), config["analysis"]),
        grid=config["mapping"]["grid"],
        defaults=config["mapping"]["defaults"],
        resolution=config["mapping"]["resolution"],
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/analysis_validate/{{dataset}}.log",
    script:
        "../scripts/analysis_validate.py"


rule analysis_summary:
    input:
        nca=expand(f"{R}/nca/{{dataset}}.parquet", dataset=DATASETS),
        optimisation=expand(f"{R}/optimisation/{{dataset}}.parquet", dataset=TRAIN),
        validation=expand(f"{R}/validation/{{dataset}}.parquet", dataset=TEST),
        naive=expand(f"{R}/tables/naive/{{dataset}}.parquet", dataset=DATASETS),
        verify=[f"{R}/verify/{d}/{c}.json" for d in DATASETS for c in SAMPLES[d]["verify"]],
    output:
        summary=report(f"{R}/summary.md", caption="../report/summary.rst", category="Summary"),
        fig5=report(f"{R}/figures/fig5.png", caption="../report/fig5.rst", category="Figures"),
        fig6=report(f"{R}/figures/fig6.png", caption="../report/fig6.rst", category="Figures"),
        fig7=report(f"{R}/figures/fig7.png", caption="../report/fig7.rst", category="Figures"),
        fig8=report(f"{R}/figures/fig8.png", caption="../report/fig8.rst", category="Figures"),
        **{name: report(f"{R}/tables/{name}.csv", caption="../report/tables.rst", category="Tables")
           for name in SUMMARY_TABLES},
    params:
        run_info=lambda wc: W.run_info(config, DATASETS, TRAIN, TEST, CLOUD_SETS),
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/analysis_summary.log",
    script:
        "../scripts/analysis_summary.py"
