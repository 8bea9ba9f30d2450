from octotune.workflow import job_log, nca_job

with job_log(snakemake.log[0]):
    nca_job(snakemake.input.dataset, snakemake.input.reduction, snakemake.params.nca, snakemake.output[0])
