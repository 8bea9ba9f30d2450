# Data sets: synthetic rendering (the embedded default) and the keyframe pose join.


rule datasets_synth:
    output:
        directory(f"{R}/datasets/{{dataset}}"),
    params:
        synth=lambda wc: W.synth_params(wc.dataset, config["datasets"]["synthetic"]),
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/datasets_synth/{{dataset}}.log",
    benchmark:
        f"{BENCH}/datasets_synth/{{dataset}}.tsv"
    script:
        "../scripts/datasets_synth.py"


rule datasets_join:
    input:
        dataset=dataset_dir,
    output:
        f"{R}/keyframes/{{dataset}}.parquet",
    params:
        tolerance=config["datasets"].get("join_tolerance"),
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/datasets_join/{{dataset}}.log",
    script:
        "../scripts/datasets_join.py"
