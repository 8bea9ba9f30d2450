from octotune.workflow import job_log, validate_job

with job_log(snakemake.log[0]):
    validate_job(snakemake.input.dataset, snakemake.input.naive, snakemake.input.traces, snakemake.input.training,
                 snakemake.params.ranks, snakemake.params.grid, snakemake.params.defaults,
                 snakemake.params.resolution, snakemake.output[0])
