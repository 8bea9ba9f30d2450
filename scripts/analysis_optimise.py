from octotune.workflow import job_log, optimise_job

with job_log(snakemake.log[0]):
    optimise_job(snakemake.input.dataset, snakemake.input.naive, snakemake.input.traces, snakemake.params.ranks,
                 snakemake.params.grid, snakemake.params.defaults, snakemake.params.resolution, snakemake.output[0])
