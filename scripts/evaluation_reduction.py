from octotune.workflow import job_log, reduction_job

with job_log(snakemake.log[0]):
    reduction_job(snakemake.input.dataset, snakemake.input.traces, snakemake.params.pairs, snakemake.output[0],
                  snakemake.wildcards.dataset)
