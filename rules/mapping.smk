# OctoMap through its own CLI (graph2tree): maps with the defaults kept for octovis, and the verification
# of the replay engine against graph2tree on a sample of cloud sets and settings in every run.


rule mapping_graph2tree:
    input:
        f"{R}/graphs/{{dataset}}/{{cloud_set}}.graph",
    output:
        ot=f"{R}/maps/{{dataset}}/{{cloud_set}}.default.ot",
        bt=f"{R}/maps/{{dataset}}/{{cloud_set}}.default.bt",
    params:
        mapping={k: config["mapping"][k] for k in ("resolution", "max_range", "defaults")},
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/mapping_graph2tree/{{dataset}}/{{cloud_set}}.log",
    benchmark:
        f"{BENCH}/mapping_graph2tree/{{dataset}}/{{cloud_set}}.tsv"
    script:
        "../scripts/mapping_graph2tree.py"


rule mapping_verify:
    input:
        graph=f"{R}/graphs/{{dataset}}/{{cloud_set}}.graph",
        trace=trace_of_cloud_set,
    output:
        f"{R}/verify/{{dataset}}/{{cloud_set}}.json",
    params:
        mapping={k: config["mapping"][k] for k in ("resolution", "max_range")},
        settings=lambda wc: W.verification_settings(wc.dataset, wc.cloud_set, config),
    conda:
        "../envs/octotune.yaml"
    log:
        f"{LOGS}/mapping_verify/{{dataset}}/{{cloud_set}}.log",
    benchmark:
        f"{BENCH}/mapping_verify/{{dataset}}/{{cloud_set}}.tsv"
    script:
        "../scripts/mapping_verify.py"
