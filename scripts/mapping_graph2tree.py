from octotune.workflow import graph2tree_job, job_log

with job_log(snakemake.log[0]):
    graph2tree_job(snakemake.input[0], snakemake.output.ot, snakemake.output.bt, snakemake.params.mapping,
                   snakemake.log[0] + ".graph2tree")
