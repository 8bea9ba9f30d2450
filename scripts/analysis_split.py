from octotune.workflow import job_log, split_job

with job_log(snakemake.log[0]):
    split_job(snakemake.params.train, snakemake.params.test, snakemake.output[0])
