# Point clouds: one job per (data set, matcher setting) runs StereoSGBM once per keyframe and writes the
# trace of every speckle variant (DESIGN.md, "Speed" 1 and 2).  The clouds themselves are not kept; a scan
# graph is made again, exactly, for the few cloud sets that graph2tree maps.


rule stereo_clouds:
    input:
        dataset=dataset_dir,
        keyframes=f"{R}/keyframes/{{dataset}}.parquet",
    output:
        traces=expand(f"{R}/traces/{{{{dataset}}}}/{{{{matcher}}}}/{{speckle}}.npz", speckle=SPECKLES),
        naive=f"{R}/naive/{{dataset}}/{{matcher}}.parquet",
    params:
        matcher=lambda wc: P.parse_matcher_id(wc.matcher),
        speckles=P.speckle_settings(PC_GRID),
        point_cloud={k: v for k, v in config["point_cloud"].items() if k != "grid"},
        mapping={k: config["mapping"][k] for k in ("resolution", "max_range")},
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/stereo_clouds/{{dataset}}/{{matcher}}.log",
    benchmark:
        f"{BENCH}/stereo_clouds/{{dataset}}/{{matcher}}.tsv"
    script:
        "../scripts/stereo_clouds.py"


rule stereo_graph:
    input:
        dataset=dataset_dir,
        keyframes=f"{R}/keyframes/{{dataset}}.parquet",
    output:
        f"{R}/graphs/{{dataset}}/{{cloud_set}}.graph",
    params:
        cloud_set=lambda wc: P.parse_cloud_set_id(wc.cloud_set),
        point_cloud={k: v for k, v in config["point_cloud"].items() if k != "grid"},
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/stereo_graph/{{dataset}}/{{cloud_set}}.log",
    script:
        "../scripts/stereo_graph.py"
