from octotune.workflow import job_log, tables_job

with job_log(snakemake.log[0]):
    tables_job(snakemake.input.reduction, snakemake.input.naive, snakemake.output.reduction, snakemake.output.naive)
