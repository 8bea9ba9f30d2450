from octotune.workflow import job_log, join_job

with job_log(snakemake.log[0]):
    join_job(snakemake.input.dataset, snakemake.output[0], snakemake.params.tolerance)
