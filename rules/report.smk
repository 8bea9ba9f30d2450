# Pictures for `snakemake --report`: what a person would rather look at than read.


rule report_pictures:
    input:
        dataset=dataset_path(REPORT_DATASET),
        keyframes=f"{R}/keyframes/{REPORT_DATASET}.parquet",
        optimisation=f"{R}/optimisation/{REPORT_DATASET}.parquet",
        traces=traces_of(REPORT_DATASET),
    output:
        pair=report(f"{R}/pictures/stereo_pair.png", caption="../report/stereo_pair.rst", category="Pictures"),
        disparity=report(f"{R}/pictures/disparity.png", caption="../report/disparity.rst", category="Pictures"),
        cloud=report(f"{R}/pictures/cloud.png", caption="../report/cloud.rst", category="Pictures"),
        maps=report(f"{R}/pictures/maps.png", caption="../report/maps.rst", category="Pictures"),
    params:
        point_cloud=config["point_cloud"],
        mapping=config["mapping"],
        dataset=REPORT_DATASET,
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/report_pictures.log",
    script:
        "../scripts/report_pictures.py"
